//! Any bytes given to the demo reader, as a finished demo and as a recording cut short:
//! an error or a demo whose values pass validation, never a panic, hang or huge
//! allocation.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.mcap");
    if let Ok(demo) = lfd_demos::read::read_demo_bytes(data, path) {
        assert!(demo.validate().is_ok());
    }
    if let Ok(demo) = lfd_demos::read::read_partial_bytes(data, path) {
        assert!(demo.validate().is_ok());
    }
});
