//! Task definitions: success conditions and scene-building errors, in one test binary.

mod build_errors;
mod conditions;
