//! `field-stps`: gpstps's `stps` with this crate's tasks in it.

fn main() -> std::process::ExitCode {
    field_tasks::link();
    gpstps::run_cli()
}
