//! Per-run random streams that depend on (seed, run index) only.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// SplitMix64's output function (Steele, Lea & Flood 2014; the constants of
/// Vigna's reference `splitmix64.c`).
#[inline]
pub fn splitmix64_mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

const GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// The generator of run `run_index`: the 256-bit Xoshiro256++ state is four
/// consecutive outputs of a SplitMix64 stream started at
/// `mix(seed) ⊕ mix(run_index + γ)` (γ the golden-ratio increment). Runs are
/// independent of the thread, the shard and the order they run in.
pub fn run_rng(seed: u64, run_index: u64) -> Xoshiro256PlusPlus {
    let mut state = splitmix64_mix(seed) ^ splitmix64_mix(run_index.wrapping_add(GAMMA));
    let mut bytes = [0u8; 32];
    for chunk in bytes.chunks_exact_mut(8) {
        state = state.wrapping_add(GAMMA);
        chunk.copy_from_slice(&splitmix64_mix(state).to_le_bytes());
    }
    Xoshiro256PlusPlus::from_seed(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn splitmix_reference_values() {
        // Vigna's splitmix64.c with state 0: the first outputs are
        // mix(γ), mix(2γ): 0xe220a8397b1dcdaf, 0x6e789e6aa1b965f4.
        assert_eq!(splitmix64_mix(GAMMA), 0xe220_a839_7b1d_cdaf);
        assert_eq!(splitmix64_mix(GAMMA.wrapping_mul(2)), 0x6e78_9e6a_a1b9_65f4);
    }

    #[test]
    fn streams_differ_per_run_and_seed() {
        let a: u64 = run_rng(1, 0).random();
        let b: u64 = run_rng(1, 1).random();
        let c: u64 = run_rng(2, 0).random();
        let a2: u64 = run_rng(1, 0).random();
        assert_eq!(a, a2);
        assert!(a != b && a != c && b != c);
    }
}
