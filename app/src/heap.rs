//! The C heap's settings for commands that allocate and free large blocks over and over.
//!
//! glibc serves blocks over 128 KB with `mmap` and gives them back with `munmap`, and
//! trims the top of its heaps, so the kernel clears their pages again at the next
//! request. Training is one such command: libtorch allocates and frees every batch's
//! activations, gradients and convolution buffers (several MB each), and training the
//! towel model on a 2-core machine spent 15 % of its wall time there, all of it system
//! time. Ranking is another: every cloud's basis and screening factorisations are N×N
//! matrices (170 KB at 150 points), made and dropped per cloud, and preparing one cloud
//! over and over took 1.6 ms each with the default heap, 1.0 ms with the blocks kept.
//! Kept in the heap, the freed blocks are reused as they are.

// `mallopt` is a C function; it only changes how the C heap serves later requests.
#![allow(unsafe_code)]

/// Lets glibc's heap keep the memory it is given back instead of returning it to the
/// kernel: no `mmap` for large blocks, no trimming, and 256 MB of headroom per heap
/// extension. The process's memory then stays at its peak until it exits, which suits a
/// command that does its work and ends.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
pub fn keep_freed_memory() {
    // SAFETY: `mallopt` takes plain integers, and these are parameters glibc documents;
    // it returns 0 for one it rejects, which leaves the heap as it was.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, libc::c_int::MAX);
        libc::mallopt(libc::M_TOP_PAD, 256 << 20);
    }
}

/// Elsewhere than on glibc the heap keeps its own settings.
#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
pub fn keep_freed_memory() {}
