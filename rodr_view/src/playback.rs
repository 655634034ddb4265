//! A recorded bag, served with the SDK's playback control (play, pause, seek, speed): messages
//! go out at their log times scaled by the speed, read from the bag as they are due
//! ([`bags::Bag::messages_from`]), so memory stays that of one chunk whatever the bag's length;
//! a seek reads from the chunk that holds the new time. The recorded parameters are the
//! viewer's parameter panel, read-only.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use bags::{Bag, BagMessage};
use foxglove::websocket::{
    PlaybackCommand, PlaybackControlRequest, PlaybackState, PlaybackStatus, ServerListener, Status,
};
use foxglove::{Context, WebSocketServerHandle};

use crate::derived::{Derived, ERROR_SCHEMA};
use crate::error::ViewError;
use crate::outlet::{send_error, Outlet, ERROR_TOPIC};
use crate::params::{to_viewer, Handoff, ParamRequest};
use crate::run_msg::run_msg;
use crate::server::{self, Offer};

/// How long the player sleeps at most before it looks at the controls again.
const TICK: Duration = Duration::from_millis(50);
/// How often (bag time) the server's time is broadcast, ns.
const TIME_EVERY_NS: u64 = 50_000_000;

/// What `rodr-view BAG` is told.
#[derive(Debug, Clone)]
pub struct PlaybackOptions {
    pub bag: PathBuf,
    pub address: std::net::SocketAddr,
    pub rate_hz: f64,
    /// Messages queued per client before the oldest are dropped.
    pub client_backlog: usize,
    /// The initial speed (1 = as recorded).
    pub speed: f32,
    /// Play at once instead of waiting paused for a client's play.
    pub play: bool,
}

/// The state the clients control.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Control {
    status: PlaybackStatus,
    speed: f32,
    /// The position, ns: the last message's log time, or where a seek goes.
    current_ns: u64,
    /// A seek not yet carried out.
    seek_ns: Option<u64>,
    /// Counts changes of status and speed: the player takes its time anchor again.
    epoch: u64,
}

#[derive(Debug)]
struct Shared {
    ctl: Mutex<Control>,
    wake: Condvar,
    range: (u64, u64),
}

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, Control> {
        self.ctl
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn state(c: &Control, did_seek: bool, request_id: Option<String>) -> PlaybackState {
        PlaybackState {
            status: c.status,
            current_time: c.current_ns,
            playback_speed: c.speed,
            did_seek,
            request_id,
        }
    }
}

/// The server's listener: applies the clients' playback requests.
#[derive(Debug)]
struct Controls(Arc<Shared>);

impl ServerListener for Controls {
    fn on_playback_control_request(&self, r: PlaybackControlRequest) -> Option<PlaybackState> {
        let mut c = self.0.lock();
        if r.playback_speed.is_finite() && r.playback_speed > 0.0 {
            c.speed = r.playback_speed;
        }
        let (start, end) = self.0.range;
        let seek = r.seek_time.map(|t| t.clamp(start, end));
        if let Some(t) = seek {
            c.seek_ns = Some(t);
            c.current_ns = t;
        }
        c.status = match r.playback_command {
            PlaybackCommand::Pause => PlaybackStatus::Paused,
            PlaybackCommand::Play => {
                // Play at the end starts again from the beginning.
                if c.status == PlaybackStatus::Ended && seek.is_none() {
                    c.seek_ns = Some(start);
                    c.current_ns = start;
                }
                PlaybackStatus::Playing
            }
        };
        c.epoch += 1;
        self.0.wake.notify_all();
        Some(Shared::state(&c, seek.is_some(), Some(r.request_id)))
    }
}

/// The bag player: see the module doc.
pub struct Player {
    bag: Bag,
    inner: Inner,
}

/// All of the player but its bag (which the message iterator borrows).
struct Inner {
    shared: Arc<Shared>,
    outlet: Outlet,
    derived: Derived,
    params: Vec<foxglove::websocket::Parameter>,
    requests: std::sync::mpsc::Receiver<ParamRequest>,
    server: Option<WebSocketServerHandle>,
    address: std::net::SocketAddr,
    started: Instant,
}

impl std::fmt::Debug for Player {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Player")
            .field("bag", &self.bag.path())
            .field("address", &self.inner.address)
            .finish_non_exhaustive()
    }
}

/// Why the player stopped reading where it was.
enum Next {
    Send,
    Seek,
    Stop,
}

impl Player {
    /// Opens the bag (an unreadable one is an error here) and starts the server.
    pub fn start(opts: &PlaybackOptions) -> Result<Player, ViewError> {
        let bag = Bag::open(&opts.bag)?;
        let (Some(start), Some(end)) = (bag.start_time_ns(), bag.end_time_ns()) else {
            return Err(ViewError::Usage(format!(
                "{}: the bag holds no message",
                opts.bag.display()
            )));
        };
        if !(opts.speed.is_finite() && opts.speed > 0.0) {
            return Err(ViewError::Usage(format!("--speed {}: above 0", opts.speed)));
        }
        let ctx = Context::new();
        let mut outlet = Outlet::new(&ctx, opts.rate_hz)?;
        for c in bag.channels() {
            if c.message_encoding == "cdr" && msgs::definition_for(&c.ros_type).is_some() {
                outlet.add_ros(&c.topic, &c.ros_type)?;
            }
        }
        outlet.add_json(ERROR_TOPIC, "rodr_view/Error", ERROR_SCHEMA)?;
        let mut warnings = Vec::new();
        let rp = bags::report::run_params(
            &bag,
            bags::params::CONTROLLER_NODE,
            bags::params::PLANT_NODE,
            &mut warnings,
        )?;
        let derived = Derived::new(
            &rp.controller.joint_names,
            rp.plant.params.link.length_m,
            rp.controller.voltage_limit_v,
        );
        let params = rp
            .controller_map
            .iter()
            .flatten()
            .map(|(n, v)| to_viewer(n, v))
            .collect();
        let status = if opts.play {
            PlaybackStatus::Playing
        } else {
            PlaybackStatus::Paused
        };
        let shared = Arc::new(Shared {
            ctl: Mutex::new(Control {
                status,
                speed: opts.speed,
                current_ns: start,
                seek_ns: None,
                epoch: 0,
            }),
            wake: Condvar::new(),
            range: (start, end),
        });
        let (handoff, requests) = Handoff::new();
        let offer = Offer {
            backlog: opts.client_backlog,
            params: Some(handoff),
            listener: Some(Arc::new(Controls(shared.clone()))),
            playback: Some((start, end)),
        };
        let server = server::start(&ctx, opts.address, offer)?;
        let address = std::net::SocketAddr::new(opts.address.ip(), server.port());
        let inner = Inner {
            shared,
            outlet,
            derived,
            params,
            requests,
            server: Some(server),
            address,
            started: Instant::now(),
        };
        Ok(Player { bag, inner })
    }

    /// Where clients connect.
    pub fn address(&self) -> std::net::SocketAddr {
        self.inner.address
    }

    /// Plays until `stop` is set.
    pub fn run(self, stop: &AtomicBool) -> Result<(), ViewError> {
        let Player { bag, inner } = self;
        let mut me = inner;
        me.play(&bag, stop)?;
        if let Some(s) = me.server.take() {
            s.stop().wait_blocking();
        }
        Ok(())
    }
}

impl Inner {
    fn play(&mut self, bag: &Bag, stop: &AtomicBool) -> Result<(), ViewError> {
        let mut from = self.shared.range.0;
        'outer: while !stop.load(Ordering::Relaxed) {
            self.derived.reset();
            self.outlet.restart_limits();
            let mut last_time = 0;
            let mut anchor: Option<(Instant, u64, u64)> = None;
            for m in bag.messages_from(from) {
                let m = m?;
                match self.wait_for(m.log_time_ns, &mut anchor, stop) {
                    Next::Stop => break 'outer,
                    Next::Seek => {
                        from = self.take_seek();
                        continue 'outer;
                    }
                    Next::Send => {}
                }
                self.send(&m);
                if m.log_time_ns >= last_time + TIME_EVERY_NS {
                    last_time = m.log_time_ns;
                    self.broadcast_time(m.log_time_ns);
                }
            }
            self.finish_derived();
            self.ended();
            match self.wait_at_end(stop) {
                Some(t) => from = t,
                None => break,
            }
        }
        Ok(())
    }

    /// Waits until the message logged at `t_ns` is due at the current speed, or a seek or the
    /// stop comes first. The anchor (wall time, bag time, epoch) ties the two clocks; any change
    /// of the controls takes it again.
    fn wait_for(
        &mut self,
        t_ns: u64,
        anchor: &mut Option<(Instant, u64, u64)>,
        stop: &AtomicBool,
    ) -> Next {
        loop {
            self.answer_params();
            if stop.load(Ordering::Relaxed) {
                return Next::Stop;
            }
            let c = *self.shared.lock();
            if c.seek_ns.is_some() {
                return Next::Seek;
            }
            if c.status != PlaybackStatus::Playing {
                *anchor = None;
                self.sleep(TICK);
                continue;
            }
            let (wall, bag_t, epoch) = *anchor.get_or_insert((Instant::now(), t_ns, c.epoch));
            if epoch != c.epoch {
                *anchor = None;
                continue;
            }
            let ahead_ns = t_ns.saturating_sub(bag_t) as f64 / f64::from(c.speed);
            let due = wall + Duration::from_nanos(ahead_ns as u64);
            let now = Instant::now();
            if now >= due {
                self.shared.lock().current_ns = t_ns;
                return Next::Send;
            }
            self.sleep((due - now).min(TICK));
        }
    }

    fn sleep(&self, d: Duration) {
        let c = self.shared.lock();
        let epoch = c.epoch;
        let _ = self
            .shared
            .wake
            .wait_timeout_while(c, d, |c| c.epoch == epoch);
    }

    fn take_seek(&mut self) -> u64 {
        let mut c = self.shared.lock();
        c.seek_ns.take().unwrap_or(c.current_ns)
    }

    fn send(&mut self, m: &BagMessage) {
        let t = m.log_time_ns;
        let now = self.wall_ns();
        self.outlet.send(&m.topic, &m.data, t, now);
        if let Some(Ok(msg)) = run_msg(&m.topic, &m.data, t) {
            let outlet = &mut self.outlet;
            self.derived
                .push(&msg, &mut |s| send_error(outlet, &s, t, now));
        }
    }

    fn finish_derived(&mut self) {
        let (t, now) = (self.shared.range.1, self.wall_ns());
        let outlet = &mut self.outlet;
        self.derived.finish(&mut |s| send_error(outlet, &s, t, now));
    }

    /// The wall clock the rate limits count in, ns since the player started.
    fn wall_ns(&self) -> u64 {
        u64::try_from(self.started.elapsed().as_nanos()).unwrap_or(u64::MAX)
    }

    fn broadcast_time(&self, t_ns: u64) {
        if let Some(s) = &self.server {
            s.broadcast_time(t_ns);
        }
        self.outlet.send_stats(t_ns);
    }

    fn ended(&self) {
        let state = {
            let mut c = self.shared.lock();
            c.status = PlaybackStatus::Ended;
            c.current_ns = self.shared.range.1;
            Shared::state(&c, false, None)
        };
        if let Some(s) = &self.server {
            s.broadcast_playback_state(state);
        }
    }

    /// At the end: waits for a seek (or a play, which starts again); `None` at the stop.
    fn wait_at_end(&mut self, stop: &AtomicBool) -> Option<u64> {
        while !stop.load(Ordering::Relaxed) {
            self.answer_params();
            if let Some(t) = self.shared.lock().seek_ns.take() {
                return Some(t);
            }
            self.sleep(TICK);
        }
        None
    }

    /// The recorded parameters, read-only: a set is refused and says why.
    fn answer_params(&mut self) {
        while let Ok(r) = self.requests.try_recv() {
            match r {
                ParamRequest::Get { names, responder } => responder.respond(
                    self.params
                        .iter()
                        .filter(|p| names.is_empty() || names.contains(&p.name))
                        .cloned()
                        .collect(),
                ),
                ParamRequest::Set { params, responder } => {
                    if let Some(s) = &self.server {
                        s.publish_status(Status::error(
                            "a recorded run's parameters cannot be set: they are what the run had",
                        ));
                    }
                    let names: Vec<&String> = params.iter().map(|p| &p.name).collect();
                    responder.respond(
                        self.params
                            .iter()
                            .filter(|p| names.contains(&&p.name))
                            .cloned()
                            .collect(),
                    );
                }
            }
        }
    }
}
