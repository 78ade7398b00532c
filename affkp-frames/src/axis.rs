//! Names of a frame's three axes.

use std::fmt;

use serde::{Deserialize, Serialize};

/// One of a frame's axes. Serialised as `"x"`, `"y"` or `"z"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// The x axis (the part's principal axis in every rule).
    X,
    /// The y axis (the task axis of grasp, cut, wrap-grasp and pound).
    Y,
    /// The z axis.
    Z,
}

impl Axis {
    /// The column of the rotation matrix that holds this axis (0, 1, 2).
    pub const fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        })
    }
}
