//! The `unfold` binary: argument parsing and presentation around the library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
