//! `rodr_controller`: the RODR controller node (`rodr_controller [--ros-args ...]`) and, with the
//! `offline` feature, the offline closed-loop runner (`rodr_controller offline --scenario ...`).

mod node;
#[cfg(feature = "offline")]
mod offline_cli;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("offline") {
        #[cfg(feature = "offline")]
        std::process::exit(offline_cli::main(&args));
        #[cfg(not(feature = "offline"))]
        {
            eprintln!("rodr_controller: this build has no simulator (built without the `offline` feature)");
            std::process::exit(2);
        }
    }
    std::process::exit(node::main(&args));
}
