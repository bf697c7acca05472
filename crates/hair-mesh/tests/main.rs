//! Integration tests of `hair-mesh`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod io_errors;
mod io_formats;
mod io_gltf;
mod io_roundtrip;
mod query_inside;
mod sampling_poisson;
mod topology_connectivity;
mod topology_differential;
mod volume_boolean;
