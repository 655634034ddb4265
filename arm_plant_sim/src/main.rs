//! `arm_plant_sim`: the simulated electrically driven arm as a ROS 2 node (see `--help`).

mod node;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    std::process::exit(node::main(&args));
}
