//! The `lumberjack` binary: parses the command line and hands over to [`lumberjack::cli`].

fn main() -> std::process::ExitCode {
    lumberjack::cli::main()
}
