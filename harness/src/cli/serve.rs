//! `harness serve`: this project's policies (mind, expert) behind openpi's websocket protocol
//! (the server is [`crate::serve`]).

use std::net::TcpListener;
use std::path::PathBuf;

use clap::Args;
use mind::device::MindDevice;
use policy::ActionMode;

use crate::failure::Failure;
use crate::run::args::RunArgs;
use crate::run::config::PolicySpec;
use crate::serve::ServeConfig;

#[derive(Debug, Args, Clone)]
pub struct ServeArgs {
    /// mind or expert.
    #[arg(long, default_value = "mind")]
    pub policy: String,
    #[arg(long, default_value_t = 8000)]
    pub port: u16,
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    /// MinD's checkpoint folder [default: the shipped tiny checkpoint].
    #[arg(long, value_name = "DIR")]
    pub checkpoint: Option<PathBuf>,
    /// MinD with random weights (timing and plumbing only), drawn from seed 0 for every
    /// connection.
    #[arg(long, conflicts_with = "checkpoint")]
    pub random_init: bool,
    /// The preset --random-init builds.
    #[arg(long, default_value = "tiny")]
    pub mind_config: String,
    /// The action mode MinD acts in [default: the checkpoint's own; ee_delta for a checkpoint
    /// with a model per mode (the shipped one) and for random weights].
    #[arg(long)]
    pub action_mode: Option<String>,
    /// Where MinD computes: cpu, wgpu, cuda or libtorch (see `harness run --help`) [default: cpu].
    #[arg(long, value_name = "DEVICE")]
    pub device: Option<MindDevice>,
    /// Stop after this many connections (for tests) [default: serve forever].
    #[arg(long)]
    pub connections: Option<usize>,
    /// Clients served at once (each has its own policy instance and thread); one more is
    /// answered HTTP 503 with the reason.
    #[arg(long, default_value_t = 64)]
    pub max_connections: usize,
    /// Close a client's connection after this many seconds without a message from it, freeing its
    /// slot (a client that vanished without closing holds it otherwise) [default: never].
    #[arg(long, value_name = "SECONDS")]
    pub idle_timeout: Option<f64>,
}

pub fn serve(args: ServeArgs) -> Result<(), Failure> {
    if !["mind", "expert"].contains(&args.policy.as_str()) {
        return Err(Failure::Input(format!(
            "--policy {}: harness serve serves mind or expert",
            args.policy
        )));
    }
    // The same resolution as a run's: the checkpoint is loaded once here to refuse a broken one.
    let policy = crate::run::config::resolve_policy(&RunArgs {
        policy: Some(args.policy.clone()),
        checkpoint: args.checkpoint.clone(),
        random_init: args.random_init,
        mind_config: args.random_init.then(|| args.mind_config.clone()),
        device: args.device,
        ..RunArgs::default()
    })?;
    let config = ServeConfig {
        policy,
        action_mode: args
            .action_mode
            .as_deref()
            .map(|name| {
                crate::run::config::parse_action_mode(name)
                    .map_err(|e| Failure::Input(format!("--action-mode {name}: {e}")))
            })
            .transpose()?,
        connections: args.connections,
        max_connections: args.max_connections,
        idle_timeout: args
            .idle_timeout
            .map(|s| {
                std::time::Duration::try_from_secs_f64(s)
                    .ok()
                    .filter(|d| !d.is_zero())
                    .ok_or_else(|| {
                        Failure::Input(format!(
                            "--idle-timeout {s}: give a positive number of seconds"
                        ))
                    })
            })
            .transpose()?,
    };
    if config.policy == PolicySpec::Expert {
        if let Some(mode) = config.action_mode.filter(|m| *m != ActionMode::EePose) {
            return Err(Failure::Input(format!(
                "--action-mode {}: the expert answers with its plan's ee_pose keyframes only; \
                 leave --action-mode out (or give ee_pose)",
                mode.name()
            )));
        }
    }
    if config.max_connections == 0 {
        return Err(Failure::Input(
            "--max-connections must be at least 1".into(),
        ));
    }
    let listener = TcpListener::bind((args.host.as_str(), args.port)).map_err(|e| {
        Failure::Input(format!("cannot listen on {}:{}: {e}", args.host, args.port))
    })?;
    let address = listener
        .local_addr()
        .map_err(|e| Failure::Input(e.to_string()))?;
    eprintln!(
        "serving {} on ws://{address} (openpi protocol)",
        args.policy
    );
    crate::serve::serve(listener, &config);
    Ok(())
}
