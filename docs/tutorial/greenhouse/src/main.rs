//! `greenhouse-stps`: gpstps's `stps` with this crate's types in it.

fn main() -> std::process::ExitCode {
    greenhouse::link();
    gpstps::run_cli()
}
