//! `rodr_controller`: the RODR controller node (`rodr_controller [--ros-args ...]`). The offline
//! closed-loop runner is `rodr-offline` (crate `closed_loop`).

mod node;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("offline") {
        eprintln!(
            "rodr_controller: the offline runner is the command `rodr-offline` (same options)"
        );
        std::process::exit(2);
    }
    std::process::exit(node::main(&args));
}
