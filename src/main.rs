//! The `stps` command-line tool. See `stps --help`.

fn main() -> std::process::ExitCode {
    gpstps::link_all();
    match gpstps::cli::main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
