//! No build step: this script exists so that `[build-dependencies]` in Cargo.toml can pin
//! the features of the proc-macros' `syn` (see the comment there and docs/ci.md).

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
}
