//! The element types [`crate::vote`] reads: `f32` (what a network predicts)
//! and `f64`.

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// An element type of the arrays [`crate::vote`] reads: `f32` or `f64`.
///
/// [`crate::vote`] reads the caller's views in place and widens each element
/// to `f64` where the arithmetic needs it, so an `f32` network output is
/// never copied, and `f32` inputs give exactly the regions that the same
/// values widened to `f64` give. The trait is sealed: only `f32` and `f64`
/// implement it.
pub trait VoteScalar: sealed::Sealed + Copy + Send + Sync + std::fmt::Debug + 'static {
    /// The value as `f64` (exact for both types).
    fn to_f64(self) -> f64;
}

impl VoteScalar for f32 {
    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

impl VoteScalar for f64 {
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
}
