//! The `immunooptidrone` binary: see [`immunooptidrone::cli`].

fn main() -> std::process::ExitCode {
    immunooptidrone::cli::main()
}
