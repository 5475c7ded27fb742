//! The CPU twin of the flight shader, file for file: [`fixed`] is `shaders/fixed.wgsl`,
//! [`drone`] is `shaders/drone.wgsl`, [`fly`] is `shaders/fly.wgsl` (and
//! `shaders/layout.wgsl` is [`crate::layout`]). Each pair holds the same functions under
//! the same names, in the same order, so that they can be read side by side; everything
//! here is integer arithmetic that both sides define identically, and the two agree bit
//! for bit (`tests/gpu_crosscheck.rs`). This layer holds no threads and no evaluator:
//! `eval::cpu` flies batches with it in parallel, the GPU evaluator uploads what the
//! shader needs.
//!
//! **The twin rule** (checked by `tests/twins.rs`, which reads both files of each pair as
//! text): the functions of a pair's two files, in file order, have the same names, except
//! those marked as having no twin. The functions counted are the top-level `fn`s of a
//! WGSL file; in a Rust file, the top-level `fn`s and the methods of an `impl T` or
//! `impl Trait for T` block, method `m` of `T` counted as `t_m` (`T` in snake case), the
//! WGSL spelling of a method (`Tables::cos` is the shader's `tables_cos`). Test modules
//! are not counted. A function with no twin is marked by the comment line
//!
//! - `// twin: gpu-only` in a shader: it exists only on the GPU, to schedule its work
//!   (`fly.wgsl`'s `prog_word`, `resume`, `flat_index`, `enqueue` and the entry points
//!   `fly_drones`, `fly_queued_slice`, `next_slice`) or to spell out what Rust's standard
//!   library has (`fixed.wgsl`'s `rem_euclid`, Rust's `i32::rem_euclid`);
//! - `// twin: cpu-only` in a Rust file: a host-only helper ([`fixed::Tables::new`] and
//!   `Tables`'s `Default`, which build the tables the shader reads from a binding);
//!
//! placed among the lines directly above the `fn` (its doc comment and attributes), by
//! convention first. A marked function must not appear on the other side at all. A
//! function's parameters may differ between the twins (the Rust takes as arguments what
//! the shader reads from its bindings); its body keeps the shader's shape.

pub mod drone;
pub mod fixed;
pub mod fly;
