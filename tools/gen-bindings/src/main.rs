//! `cargo run -p lhvp-gen-bindings`: write `bindings/c/lhvp_msgs.h`;
//! with `--check`, exit 1 when the checked-in header is not the generated
//! one.

use std::process::ExitCode;

fn main() -> ExitCode {
    let check = std::env::args().any(|a| a == "--check");
    let header = match lhvp_gen_bindings::header() {
        Ok(h) => h,
        Err(e) => {
            eprintln!("generating the header: {e}");
            return ExitCode::from(1);
        }
    };
    let path = lhvp_gen_bindings::workspace_root().join(lhvp_gen_bindings::HEADER);
    if check {
        let now = std::fs::read_to_string(&path).unwrap_or_default();
        if now == header {
            return ExitCode::SUCCESS;
        }
        eprintln!(
            "{} is not the header generated from lhvp-msgs: run `cargo run -p lhvp-gen-bindings`",
            path.display()
        );
        return ExitCode::from(1);
    }
    if let Err(e) = std::fs::write(&path, header) {
        eprintln!("{}: {e}", path.display());
        return ExitCode::from(1);
    }
    println!("wrote {}", path.display());
    ExitCode::SUCCESS
}
