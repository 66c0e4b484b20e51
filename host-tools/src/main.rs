//! The `hinf` command line.
fn main() -> std::process::ExitCode {
    host_tools::cli::main()
}
