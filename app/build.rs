//! The binary embeds Python (the simulator) and links libtorch (the appearance CNN):
//! give it rpaths to the environment's libpython and libtorch.
fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
    // tch gives downstream binaries no rpath to libtorch.
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
