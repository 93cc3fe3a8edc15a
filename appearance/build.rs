//! Test binaries load libtorch: give them an rpath to the environment's copy (tch sets
//! none for downstream binaries).
fn main() {
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
