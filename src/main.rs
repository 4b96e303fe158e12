//! The `stps` command-line tool. See `stps --help`.

fn main() -> std::process::ExitCode {
    gpstps::run_cli()
}
