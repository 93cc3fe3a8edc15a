//! The binary embeds Python (the simulator): give them an rpath to the venv's libpython.
fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
}
