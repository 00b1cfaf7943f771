//! The extension links against torch's libtorch but ships none of it: it lives at
//! site-packages/saac/_core*.so, so an rpath relative to it finds site-packages/torch/lib.

use std::env;
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let origin = match env::var("CARGO_CFG_TARGET_OS").as_deref() {
        Ok("macos") => "@loader_path",
        Ok("windows") => return,
        _ => "$ORIGIN",
    };
    println!("cargo:rustc-link-arg-cdylib=-Wl,-rpath,{origin}/../torch/lib");

    // torch-sys keeps the libtorch directory of its first build; pip's isolated builds bring torch in a new
    // temporary environment each time (PYTHONPATH), so a relink in a reused target dir links this build's torch.
    println!("cargo:rerun-if-env-changed=PYTHONPATH");
    println!("cargo:rerun-if-env-changed=PYO3_PYTHON");
    if let Some(lib) = torch_lib_dir() {
        println!("cargo:rustc-link-search=native={lib}");
    }
}

/// torch/lib of the Python that maturin builds for, found without importing torch.
fn torch_lib_dir() -> Option<String> {
    let python = env::var("PYO3_PYTHON").unwrap_or_else(|_| "python3".to_owned());
    let script = "import importlib.util, os; print(os.path.join(importlib.util.find_spec('torch').submodule_search_locations[0], 'lib'))";
    let out = Command::new(python).args(["-c", script]).output().ok()?;
    let lib = String::from_utf8(out.stdout).ok()?.trim().to_owned();
    (out.status.success() && !lib.is_empty()).then_some(lib)
}
