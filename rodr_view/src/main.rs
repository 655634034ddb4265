//! `rodr-view [BAG]`: see the library's doc and the README's "Watch it live".

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use rodr_view::live::{Live, LiveOptions};
use rodr_view::playback::{PlaybackOptions, Player};
use rodr_view::server::{parse_address, BACKLOG_PER_CLIENT, DEFAULT_ADDRESS};
use rodr_view::ViewError;

/// A Foxglove WebSocket view of a running rodr pair (no BAG), or of a recorded bag with playback
/// control. Open it in Foxglove or Lichtblick (Open connection → Foxglove WebSocket) with the
/// layout docs/foxglove/rodr.json.
#[derive(Debug, Parser)]
#[command(name = "rodr-view", version)]
struct Cli {
    /// A bag to serve (an MCAP file or a split bag's directory) instead of the live run.
    bag: Option<PathBuf>,
    /// Where the server listens (HOST:PORT; port 0 lets the OS choose).
    #[arg(long, default_value = DEFAULT_ADDRESS)]
    address: String,
    /// At most this many messages per second on each channel (0: every message).
    #[arg(long, default_value_t = 200.0)]
    rate_hz: f64,
    /// Messages queued for each client before the oldest are dropped (a client that does not
    /// keep up loses messages; the run and the other clients do not wait for it).
    #[arg(long, default_value_t = BACKLOG_PER_CLIENT)]
    client_backlog: usize,
    /// A bag's initial playback speed (1: as recorded).
    #[arg(long, default_value_t = 1.0)]
    speed: f32,
    /// A bag plays at once instead of waiting paused for a client's play.
    #[arg(long)]
    play: bool,
    /// Live: read the run's topics reliably, as the recorder does (every message, where the
    /// rate limit is off), instead of best effort (the view then never holds a writer back).
    #[arg(long)]
    reliable: bool,
    /// Live: the controller whose parameters the viewer shows and sets.
    #[arg(long, default_value = "/rodr_controller")]
    controller_node: String,
    /// Live: the plant or driver whose `link.length_m` the derived error uses, if it answers.
    #[arg(long, default_value = "/arm_plant_sim")]
    plant_node: String,
}

const EXIT_USAGE: u8 = 2;

fn run(cli: Cli, ros_args: Vec<String>) -> Result<(), ViewError> {
    if !(cli.rate_hz.is_finite() && cli.rate_hz >= 0.0) {
        return Err(ViewError::Usage(format!(
            "--rate-hz {}: 0 (every message) or above",
            cli.rate_hz
        )));
    }
    let address = parse_address(&cli.address)?;
    if cli.client_backlog == 0 {
        return Err(ViewError::Usage(
            "--client-backlog 0: at least 1".to_owned(),
        ));
    }
    // One malloc arena before any thread starts (the server's runtime, DDS's): as the recorder.
    if let Err(w) = rodr_ros::realtime::limit_malloc_arenas(1) {
        eprintln!("rodr-view: warning: {w}");
    }
    let stop = rodr_ros::install_shutdown_flag()?;
    let say = |a: std::net::SocketAddr, what: &str| {
        eprintln!("rodr-view: serving {what} on ws://{a} (Foxglove: Open connection → Foxglove WebSocket)");
    };
    match cli.bag {
        Some(bag) => {
            if !ros_args.is_empty() {
                return Err(ViewError::Usage(
                    "--ros-args: a bag is served without DDS".to_owned(),
                ));
            }
            let opts = PlaybackOptions {
                bag: bag.clone(),
                address,
                rate_hz: cli.rate_hz,
                client_backlog: cli.client_backlog,
                speed: cli.speed,
                play: cli.play,
            };
            let p = Player::start(&opts)?;
            say(p.address(), &bag.display().to_string());
            p.run(&stop)
        }
        None => {
            let opts = LiveOptions {
                address,
                rate_hz: cli.rate_hz,
                client_backlog: cli.client_backlog,
                reliable: cli.reliable,
                controller_node: cli.controller_node,
                plant_node: cli.plant_node,
                ros_args,
            };
            let live = Live::start(&opts)?;
            say(live.address(), "the live run");
            live.run(&stop, &mut |m| eprintln!("{m}"))
        }
    }
}

fn main() -> ExitCode {
    // Everything from the first `--ros-args` on is ROS's, as rcl nodes take it.
    let (argv, ros_args) = rodr_ros::ros_args::split_at_ros_args(std::env::args().collect());
    let cli = Cli::parse_from(argv);
    match run(cli, ros_args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rodr-view: error: {e}");
            if e.is_usage() {
                ExitCode::from(EXIT_USAGE)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
