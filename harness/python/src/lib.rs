//! The harness's Python package, native part (`harness._native`): the engine's episodes as
//! gymnasium's environments need them. [`slots`] is the stepping code, free of Python and tested
//! in Rust; `python` (the `python` feature, which maturin turns on) is the pyo3 module over it.
//! The gymnasium classes themselves are Python (`python/harness/`).

pub mod slots;

#[cfg(feature = "python")]
mod python;
