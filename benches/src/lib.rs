//! Shared helpers for the criterion benches (fixture loading, synthetic inputs).
