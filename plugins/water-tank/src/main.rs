//! `tank-stps`: gpstps's `stps` with this crate's types in it.

fn main() -> std::process::ExitCode {
    water_tank::link();
    gpstps::run_cli()
}
