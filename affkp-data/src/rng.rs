//! Seed mixing: every random choice of the crate derives from one `u64`.

/// SplitMix64 (Steele, Lea and Flood, OOPSLA 2014; the constants of
/// `java.util.SplittableRandom`): a fast, well-mixed bijection of `u64`,
/// used as a counter-based generator for per-pixel noise.
pub(crate) const fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A seed for stream `stream` of master seed `seed` (e.g. scene `i` of a
/// data set), independent of the order streams are used in.
pub const fn mix(seed: u64, stream: u64) -> u64 {
    splitmix64(seed ^ splitmix64(stream))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_values() {
        // First outputs of SplitMix64 seeded with 0 (state advanced by the
        // golden gamma before mixing), as in the reference implementation.
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
        assert_eq!(splitmix64(0x9e37_79b9_7f4a_7c15), 0x6e78_9e6a_a1b9_65f4);
    }

    #[test]
    fn streams_differ() {
        let seeds: std::collections::HashSet<u64> = (0..1000).map(|i| mix(42, i)).collect();
        assert_eq!(seeds.len(), 1000);
        assert_ne!(mix(1, 0), mix(0, 1));
    }
}
