//! Float functions without the standard library.
//!
//! With `std` the crate calls the inherent `f64` methods (`sin_cos`, `exp`, ...) and
//! this module is empty, so the std build is unchanged bit for bit. Without `std`
//! those methods do not exist; [`Float`], imported where they are called, gives them
//! from libm (musl's implementations: results may differ from the platform's libm in
//! the last bit).

/// The `f64` methods of std that core lacks, from libm.
#[cfg(not(feature = "std"))]
pub(crate) trait Float: Sized {
    fn sqrt(self) -> Self;
    fn sin(self) -> Self;
    fn exp(self) -> Self;
    fn sin_cos(self) -> (Self, Self);
}

#[cfg(not(feature = "std"))]
impl Float for f64 {
    #[inline]
    fn sqrt(self) -> f64 {
        libm::sqrt(self)
    }
    #[inline]
    fn sin(self) -> f64 {
        libm::sin(self)
    }
    #[inline]
    fn exp(self) -> f64 {
        libm::exp(self)
    }
    #[inline]
    fn sin_cos(self) -> (f64, f64) {
        libm::sincos(self)
    }
}
