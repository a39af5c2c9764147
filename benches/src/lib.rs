//! criterion benchmarks of ibsr live in `benches/benches/`; run them with `cargo bench`.
