//! `rodr_controller`: the RODR controller node (`rodr_controller [--ros-args ...]`) and, with the
//! `offline` feature, the offline closed-loop runner (`rodr_controller offline --scenario ...`).

#[cfg(feature = "offline")]
mod offline_cli;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("offline") {
        #[cfg(feature = "offline")]
        std::process::exit(offline_cli::main(&args[1..]));
        #[cfg(not(feature = "offline"))]
        {
            eprintln!("rodr_controller: this build has no simulator (built without the `offline` feature)");
            std::process::exit(2);
        }
    }
    eprintln!("rodr_controller: node mode not built yet");
    std::process::exit(2);
}
