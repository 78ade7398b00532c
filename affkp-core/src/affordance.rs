//! The seven affordance labels of FAKP-Net (the paper "3D Affordance Keypoint
//! Detection for Robotic Manipulation", section Method, "Datasets and
//! Training"): 0 background, 1 grasp, 2 cut, 3 scoop, 4 contain, 5 pound, 6 wrap-grasp.
//! The UMD part-affordance data set numbers them 1 grasp, 2 cut, 3 scoop,
//! 4 contain, 5 pound, 6 support, 7 wrap-grasp; support is dropped (read as
//! background) and wrap-grasp becomes 6.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{CoreError, Result};

/// An affordance label. The discriminant is the label id used in label images
/// and network outputs: 0 background, 1 grasp, 2 cut, 3 scoop, 4 contain,
/// 5 pound, 6 wrap-grasp.
///
/// Serialised as its name (`"grasp"`, `"wrap-grasp"`, ...).
///
/// ```
/// use affkp_core::Affordance;
/// let a: Affordance = "wrap-grasp".parse().unwrap();
/// assert_eq!(a.id(), 6);
/// assert_eq!(Affordance::from_umd_id(7).unwrap(), a);
/// assert_eq!(Affordance::from_umd_id(6).unwrap(), Affordance::Background); // support
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[repr(u8)]
pub enum Affordance {
    /// No affordance (also UMD's "support").
    Background = 0,
    /// A handle to hold.
    Grasp = 1,
    /// A blade.
    Cut = 2,
    /// A small opening that scoops (spoon, ladle, trowel).
    Scoop = 3,
    /// A large opening that holds (bowl, mug).
    Contain = 4,
    /// A head that strikes.
    Pound = 5,
    /// A body held in the whole hand (cup, tomato).
    WrapGrasp = 6,
}

impl Affordance {
    /// Number of labels including background.
    pub const COUNT: usize = 7;

    /// All seven labels in id order.
    pub const ALL: [Affordance; 7] = [
        Affordance::Background,
        Affordance::Grasp,
        Affordance::Cut,
        Affordance::Scoop,
        Affordance::Contain,
        Affordance::Pound,
        Affordance::WrapGrasp,
    ];

    /// The six foreground affordances in id order (the paper's table columns).
    pub const FOREGROUND: [Affordance; 6] = [
        Affordance::Grasp,
        Affordance::Cut,
        Affordance::Scoop,
        Affordance::Contain,
        Affordance::Pound,
        Affordance::WrapGrasp,
    ];

    /// The label id, 0..=6.
    pub const fn id(self) -> u8 {
        self as u8
    }

    /// The label id as an index into per-class arrays.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The label with id `id` (0..=6).
    ///
    /// # Errors
    /// [`CoreError::UnknownAffordanceId`] for ids above 6.
    pub fn from_id(id: u8) -> Result<Self> {
        Self::ALL
            .get(id as usize)
            .copied()
            .ok_or(CoreError::UnknownAffordanceId(id))
    }

    /// The label for a UMD part-affordance id (0 background, 1 grasp, 2 cut,
    /// 3 scoop, 4 contain, 5 pound, 6 support, 7 wrap-grasp). Support is
    /// dropped to background and wrap-grasp becomes 6, as the paper does.
    ///
    /// # Errors
    /// [`CoreError::UnknownUmdId`] for ids above 7.
    pub fn from_umd_id(id: u8) -> Result<Self> {
        match id {
            0..=5 => Ok(Self::ALL[id as usize]),
            6 => Ok(Affordance::Background),
            7 => Ok(Affordance::WrapGrasp),
            _ => Err(CoreError::UnknownUmdId(id)),
        }
    }

    /// The name used in files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Affordance::Background => "background",
            Affordance::Grasp => "grasp",
            Affordance::Cut => "cut",
            Affordance::Scoop => "scoop",
            Affordance::Contain => "contain",
            Affordance::Pound => "pound",
            Affordance::WrapGrasp => "wrap-grasp",
        }
    }

    /// Whether this is a foreground affordance (not background).
    pub const fn is_foreground(self) -> bool {
        !matches!(self, Affordance::Background)
    }

    /// The paper's colour for this label (Fig. 4 caption), as sRGB: background
    /// white, grasp red, cut green, scoop blue, contain yellow, pound cyan,
    /// wrap-grasp purple.
    pub const fn color(self) -> [u8; 3] {
        match self {
            Affordance::Background => [255, 255, 255],
            Affordance::Grasp => [255, 0, 0],
            Affordance::Cut => [0, 255, 0],
            Affordance::Scoop => [0, 0, 255],
            Affordance::Contain => [255, 255, 0],
            Affordance::Pound => [0, 255, 255],
            Affordance::WrapGrasp => [128, 0, 128],
        }
    }
}

impl fmt::Display for Affordance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An affordance equals its canonical name ([`Affordance::name`], e.g.
/// `"wrap-grasp"`), exactly; other spellings compare unequal.
///
/// ```
/// use affkp_core::Affordance;
/// assert!(Affordance::WrapGrasp == "wrap-grasp");
/// assert!(Affordance::WrapGrasp != "wrap_grasp");
/// ```
impl PartialEq<str> for Affordance {
    fn eq(&self, other: &str) -> bool {
        self.name() == other
    }
}

/// As `PartialEq<str>`.
impl PartialEq<&str> for Affordance {
    fn eq(&self, other: &&str) -> bool {
        self.name() == *other
    }
}

impl FromStr for Affordance {
    type Err = CoreError;

    /// Parses a name as [`Affordance::name`] writes it. Also accepts the
    /// paper's and AffKp's spellings `w-grasp`, `wgrasp`, `wrap_grasp` and
    /// `wrapgrasp`, case-insensitively.
    fn from_str(s: &str) -> Result<Self> {
        let lower = s.trim().to_ascii_lowercase();
        Ok(match lower.as_str() {
            "background" | "bg" => Affordance::Background,
            "grasp" => Affordance::Grasp,
            "cut" => Affordance::Cut,
            "scoop" => Affordance::Scoop,
            "contain" => Affordance::Contain,
            "pound" => Affordance::Pound,
            "wrap-grasp" | "w-grasp" | "wgrasp" | "wrap_grasp" | "wrapgrasp" => {
                Affordance::WrapGrasp
            }
            _ => return Err(CoreError::UnknownAffordanceName(s.to_owned())),
        })
    }
}

impl TryFrom<u8> for Affordance {
    type Error = CoreError;
    fn try_from(id: u8) -> Result<Self> {
        Self::from_id(id)
    }
}

impl From<Affordance> for u8 {
    fn from(a: Affordance) -> u8 {
        a.id()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_names_round_trip() {
        for (i, a) in Affordance::ALL.iter().enumerate() {
            assert_eq!(a.id() as usize, i);
            assert_eq!(Affordance::from_id(i as u8).unwrap(), *a);
            assert_eq!(a.name().parse::<Affordance>().unwrap(), *a);
            let json = serde_json::to_string(a).unwrap();
            assert_eq!(json, format!("\"{}\"", a.name()));
            assert_eq!(serde_json::from_str::<Affordance>(&json).unwrap(), *a);
        }
        assert!(matches!(
            Affordance::from_id(7),
            Err(CoreError::UnknownAffordanceId(7))
        ));
        assert!(matches!(
            "hold".parse::<Affordance>(),
            Err(CoreError::UnknownAffordanceName(_))
        ));
        assert!(serde_json::from_str::<Affordance>("\"hold\"").is_err());
    }

    #[test]
    fn umd_ids_map_as_the_paper_says() {
        let expected = [0u8, 1, 2, 3, 4, 5, 0, 6];
        for (umd, ours) in expected.iter().enumerate() {
            assert_eq!(Affordance::from_umd_id(umd as u8).unwrap().id(), *ours);
        }
        assert!(matches!(
            Affordance::from_umd_id(8),
            Err(CoreError::UnknownUmdId(8))
        ));
    }

    #[test]
    fn colours_are_distinct_and_paper_coloured() {
        let mut seen = std::collections::HashSet::new();
        for a in Affordance::ALL {
            assert!(seen.insert(a.color()), "{a} shares a colour");
        }
        assert_eq!(Affordance::Grasp.color(), [255, 0, 0]);
        assert_eq!(Affordance::Contain.color(), [255, 255, 0]);
        assert_eq!(Affordance::Background.color(), [255, 255, 255]);
    }

    #[test]
    fn alternative_spellings() {
        for s in ["w-grasp", "wgrasp", "Wrap_Grasp", " wrapgrasp "] {
            assert_eq!(s.parse::<Affordance>().unwrap(), Affordance::WrapGrasp);
        }
    }
}
