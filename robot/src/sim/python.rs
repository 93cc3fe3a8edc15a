//! The embedded Python interpreter, started from the project's virtual environment.
//!
//! pyo3 would start whatever `python3` is first on `PATH`, which may be another
//! interpreter than the one the binary was linked against and lack PyBullet. Instead the
//! interpreter is configured with the environment's own executable (so `sys.prefix` is
//! the environment, as when that executable runs), isolated from `PYTHON*` variables and
//! without signal handlers (Ctrl-C stays with the program).

#![allow(unsafe_code)]

use std::ffi::{CStr, CString};
use std::os::unix::ffi::OsStrExt;
use std::path::PathBuf;
use std::sync::OnceLock;

use pyo3::ffi;
use pyo3::prelude::*;

use crate::error::RobotError;

/// The Python executable the simulator embeds: `LFD_PYTHON`, else the environment this
/// program was built against (`.venv/bin/python` of its checkout).
#[must_use]
pub fn python_executable() -> PathBuf {
    std::env::var_os("LFD_PYTHON")
        .map(PathBuf::from)
        .or_else(|| option_env!("PYO3_PYTHON").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from(".venv/bin/python"))
}

static STARTED: OnceLock<Result<(), String>> = OnceLock::new();

/// Runs `f` with the interpreter, starting it on first use and checking that the
/// packages the simulator needs import.
///
/// # Errors
/// [`RobotError::PythonEnvironment`] naming the environment and saying to run
/// `make setup` when it is missing or lacks PyBullet or NumPy.
pub fn with_python<R>(f: impl for<'py> FnOnce(Python<'py>) -> Result<R, RobotError>) -> Result<R, RobotError> {
    STARTED.get_or_init(start).clone().map_err(|message| RobotError::PythonEnvironment { message })?;
    Python::attach(f)
}

fn start() -> Result<(), String> {
    let executable = python_executable();
    let missing = |what: &str| {
        format!(
            "the simulator needs the project's Python environment ({}), which {what}: run `make setup` in the lfd \
             checkout, or point LFD_PYTHON at a Python with pybullet and numpy",
            executable.display()
        )
    };
    if !executable.exists() {
        return Err(missing("does not exist"));
    }
    // SAFETY: called once (OnceLock) before any other use of the interpreter by this
    // program; `Py_IsInitialized` guards against an embedder that started it already.
    // The config is initialised by CPython before use and cleared after, the executable
    // string outlives the call that copies it, and the GIL taken by initialisation is
    // released at the end so that `Python::attach` can take it from any thread.
    unsafe {
        if ffi::Py_IsInitialized() == 0 {
            let c_path =
                CString::new(executable.as_os_str().as_bytes()).map_err(|_| missing("has a NUL in its path"))?;
            let mut config = std::mem::MaybeUninit::<ffi::PyConfig>::uninit();
            ffi::PyConfig_InitIsolatedConfig(config.as_mut_ptr());
            let mut config = config.assume_init();
            config.install_signal_handlers = 0;
            let executable_field = &raw mut config.executable;
            let mut status = ffi::PyConfig_SetBytesString(&raw mut config, executable_field, c_path.as_ptr());
            if ffi::PyStatus_Exception(status) == 0 {
                status = ffi::Py_InitializeFromConfig(&raw const config);
            }
            ffi::PyConfig_Clear(&raw mut config);
            if ffi::PyStatus_Exception(status) != 0 {
                let reason = if status.err_msg.is_null() {
                    "unknown".into()
                } else {
                    CStr::from_ptr(status.err_msg).to_string_lossy()
                };
                return Err(missing(&format!("failed to start ({reason})")));
            }
            ffi::PyEval_SaveThread();
        }
    }
    Python::attach(|py| {
        PyModule::from_code(py, QUIET, c"lfd_quiet.py", c"lfd_quiet")
            .and_then(|m| m.getattr("import_packages")?.call0())
            .map(|_| ())
            .map_err(|e| missing(&format!("cannot import its packages: {e}")))
    })
}

/// PyBullet prints to stdout and stderr from C (its build time on import, a warning per
/// link without inertia when loading a description), which would mix with lfd's own
/// output and break `--json`: `quietly` runs a call with both sent to /dev/null. A failed
/// call still raises, and its exception becomes the error. The redirection is of the
/// process's descriptors, so other threads' output during such a call (a description
/// loading, a fraction of a second) is lost too.
const QUIET: &CStr = c"
import ctypes, os, threading

_libc = ctypes.CDLL(None)
# One redirection at a time: two interleaved would save each other's /dev/null as the
# descriptor to restore, and silence the process for good.
_lock = threading.Lock()

def quietly(function, args=(), kwargs=None):
    with _lock:
        return _quietly(function, args, kwargs)

def _quietly(function, args, kwargs):
    _libc.fflush(None)
    saved = os.dup(1), os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.dup2(null, 2)
    try:
        return function(*args, **(kwargs or {}))
    finally:
        _libc.fflush(None)
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)

def import_packages():
    import importlib
    for name in ('numpy', 'pybullet', 'pybullet_data'):
        quietly(importlib.import_module, (name,))
";
/// Calls `function(*args, **kwargs)` with the process's stdout and stderr silenced.
pub(crate) fn quietly<'py>(
    py: Python<'py>,
    function: &Bound<'py, PyAny>,
    args: Bound<'py, pyo3::types::PyTuple>,
    kwargs: Bound<'py, pyo3::types::PyDict>,
) -> PyResult<Bound<'py, PyAny>> {
    py.import("lfd_quiet")?.getattr("quietly")?.call1((function, args, kwargs))
}

/// A Python exception as a [`RobotError::Python`] naming the call that raised it.
pub(crate) fn python_error(call: &str) -> impl Fn(PyErr) -> RobotError + '_ {
    move |e| RobotError::Python { call: call.to_owned(), message: e.to_string() }
}
