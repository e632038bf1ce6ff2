//! The up-front memory estimate of training (`ftfof_model::train::training_memory_bytes`).

use ftfof_model::train::training_memory_bytes;

#[test]
fn the_papers_data_set_needs_megabytes_and_a_long_grid_terabytes() {
    // 1000 trials × 100 steps × 5 features, H = 64, batch 32, 2 threads, DILATE.
    let paper = training_memory_bytes(1000, 100, 5, 64, 32, 2, true);
    // data 2·1000·100·6·4 = 4.8 MB, tape 32·100·20·64·4 = 16.4 MB, DILATE 2·9·102²·8 = 1.5 MB.
    assert!((20_000_000..30_000_000).contains(&paper), "{paper}");
    // MSE has no DILATE matrices.
    assert!(training_memory_bytes(1000, 100, 5, 64, 32, 2, false) < paper);
    // DILATE's (T+2)² matrices dominate a long grid: 100 000 steps need 2·9·100 002²·8 B ≈ 1.44 TB
    // on 2 threads.
    let long = training_memory_bytes(10, 100_000, 5, 64, 32, 2, true);
    assert!(
        (1_440_000_000_000..1_500_000_000_000).contains(&long),
        "{long}"
    );
    // More trials cost linearly in the data term.
    let more = training_memory_bytes(100_000, 100, 5, 64, 32, 2, true);
    assert!(more - paper > 2 * 99_000 * 100 * 6 * 4 - 1, "{more}");
    // Saturates instead of overflowing.
    assert_eq!(
        training_memory_bytes(usize::MAX, usize::MAX, 5, 64, 32, 2, true),
        u64::MAX
    );
}
