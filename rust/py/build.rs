//! The extension links against torch's libtorch but ships none of it: it lives at
//! site-packages/saac/_core*.so, so an rpath relative to it finds site-packages/torch/lib.

fn main() {
    let origin = match std::env::var("CARGO_CFG_TARGET_OS").as_deref() {
        Ok("macos") => "@loader_path",
        Ok("windows") => return,
        _ => "$ORIGIN",
    };
    println!("cargo:rustc-link-arg-cdylib=-Wl,-rpath,{origin}/../torch/lib");
}
