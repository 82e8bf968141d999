use voxarm::cli;

fn main() {
    let cli = match cli::parse(std::env::args_os()) {
        Ok(cli) => cli,
        Err(code) => std::process::exit(code),
    };
    let code = match cli.command {
        Some(command) => cli::run(command),
        None => open_workbench(cli.project, cli.screenshots),
    };
    std::process::exit(code);
}

#[cfg(feature = "app")]
fn open_workbench(
    project: Option<std::path::PathBuf>,
    screenshots: Option<std::path::PathBuf>,
) -> i32 {
    match voxarm::app::run(project, screenshots) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e:#}");
            1
        }
    }
}

#[cfg(not(feature = "app"))]
fn open_workbench(
    _project: Option<std::path::PathBuf>,
    _screenshots: Option<std::path::PathBuf>,
) -> i32 {
    eprintln!(
        "error: this voxarm was built without the `app` feature; rebuild with default features or use a subcommand (voxarm --help)"
    );
    1
}
