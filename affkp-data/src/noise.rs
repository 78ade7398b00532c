//! The depth sensor's error model: Kinect-like axial noise, disparity
//! quantisation and missing depth.

use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result};

/// The depth sensor's error model (structured-light Kinect).
///
/// - Axial noise, Gaussian with the standard deviation of Nguyen, Izadi and
///   Lovell (3DIMPVT 2012, "Modeling Kinect sensor noise for improved 3D
///   reconstruction and tracking", the axial model fitted there):
///   `sigma_z = 0.0012 + 0.0019 (z - 0.4)^2 + (0.0001 / sqrt(z)) theta^2 / (pi/2 - theta)^2`
///   metres, `theta` the angle between the ray and the surface normal.
/// - Quantisation of the disparity: depth comes in steps of
///   `2.85e-3 z^2` metres (Khoshelham and Oude Elberink, Sensors 2012, the
///   depth resolution with the normalised disparity coefficient
///   m/(f b) = 2.85e-3 1/m),
///   then rounding to whole millimetres.
/// - Missing depth: at grazing angles (the drop probability ramps from 0 at
///   `grazing_deg[0]` to 1 at `grazing_deg[1]`), next to depth jumps larger
///   than `edge_jump_m` (probability `edge_dropout`), at random
///   (`random_dropout`), and outside `range_m`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthNoise {
    /// Apply the axial noise.
    pub axial: bool,
    /// Apply the disparity quantisation.
    pub quantize: bool,
    /// Grazing-angle drop ramp, degrees.
    pub grazing_deg: [f64; 2],
    /// A depth jump to a 4-neighbour larger than this (metres) marks an edge.
    pub edge_jump_m: f64,
    /// Probability that an edge pixel has no depth.
    pub edge_dropout: f64,
    /// Probability that any pixel has no depth.
    pub random_dropout: f64,
    /// Valid depth range, metres.
    pub range_m: [f64; 2],
}

impl Default for DepthNoise {
    fn default() -> Self {
        DepthNoise {
            axial: true,
            quantize: true,
            grazing_deg: [72.0, 86.0],
            edge_jump_m: 0.02,
            edge_dropout: 0.5,
            random_dropout: 0.002,
            range_m: [0.3, 3.5],
        }
    }
}

impl DepthNoise {
    /// An ideal sensor: exact depth rounded to millimetres, nothing missing
    /// but what lies outside the range.
    pub fn none() -> Self {
        DepthNoise {
            axial: false,
            quantize: false,
            grazing_deg: [90.0, 90.0],
            edge_jump_m: f64::INFINITY,
            edge_dropout: 0.0,
            random_dropout: 0.0,
            range_m: [0.01, 65.0],
        }
    }

    /// The standard deviation of the axial noise (metres) at depth `z`
    /// (metres) and incidence angle `theta` (radians), Nguyen et al. 2012.
    pub fn sigma_m(z: f64, theta: f64) -> f64 {
        let theta = theta.clamp(0.0, 1.5);
        let g = theta * theta / ((std::f64::consts::FRAC_PI_2 - theta).powi(2));
        0.0012 + 0.0019 * (z - 0.4).powi(2) + 0.0001 / z.max(1e-3).sqrt() * g
    }

    /// Checks the values.
    ///
    /// # Errors
    /// [`DataError::InvalidConfig`] naming the bad field.
    pub fn validate(&self) -> Result<()> {
        let p = |x: f64| (0.0..=1.0).contains(&x);
        if !p(self.edge_dropout) || !p(self.random_dropout) {
            return Err(DataError::InvalidConfig(format!(
                "dropout probabilities {} / {} must lie in [0, 1]",
                self.edge_dropout, self.random_dropout
            )));
        }
        let [a, b] = self.grazing_deg;
        if !(a.is_finite() && b.is_finite() && a <= b) {
            return Err(DataError::InvalidConfig(format!(
                "grazing_deg {:?}",
                self.grazing_deg
            )));
        }
        let [lo, hi] = self.range_m;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi && hi <= 65.5) {
            return Err(DataError::InvalidConfig(format!(
                "range_m {:?} (0 < lo < hi <= 65.5)",
                self.range_m
            )));
        }
        if self.edge_jump_m.is_nan() || self.edge_jump_m <= 0.0 {
            return Err(DataError::InvalidConfig(format!(
                "edge_jump_m {}",
                self.edge_jump_m
            )));
        }
        Ok(())
    }
}
