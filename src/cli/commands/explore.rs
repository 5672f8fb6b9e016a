//! `shadelab explore`: a local page to see the modes side by side, live.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use super::say;
use crate::cli::explore::{url, Config, Server};

pub(super) const AFTER_HELP: &str = "Serves a page (embedded in the binary: no network needed) with every mode side by side\nagainst the reference, heat maps and the figures table, and its HTTP API:\n  GET /api/render?shading=MODE&<scene>   PNG, the pixels of `shadelab render`\n  GET /api/figures?<scene>               JSON, the figures of `shadelab compare`\nwhere <scene> is the scene flags without their dashes (mesh=sphere:16x8&light-dir=1,1,1).\nRuns until Ctrl-C.\n\nExamples:\n  shadelab explore --open\n  shadelab explore --port 0 --mesh-dir assets/meshes";

/// `explore` options.
#[derive(Debug, Args)]
pub struct ExploreArgs {
    /// Address to listen on; anything but a loopback address makes the page reachable from the network
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    /// Port (0 takes a free one)
    #[arg(long, default_value_t = 8077)]
    pub port: u16,
    /// Folder whose .obj files the page may load, by file name
    #[arg(long, value_name = "DIR")]
    pub mesh_dir: Option<PathBuf>,
    /// Open the page in a browser (xdg-open); never fails the command
    #[arg(long)]
    pub open: bool,
}

pub(super) fn run(a: ExploreArgs) -> Result<()> {
    let server = Server::start(Config {
        host: a.host.clone(),
        port: a.port,
        mesh_dir: a.mesh_dir.clone(),
        ..Config::default()
    })?;
    let link = url(&a.host, server.addr());
    if !server.is_loopback() {
        eprintln!(
            "warning: listening on {}: the page and its API are reachable from the network",
            server.addr()
        );
    }
    // Handlers first, so a Ctrl-C right after the line stops cleanly too.
    let (tx, rx) = std::sync::mpsc::channel();
    let handler = ctrlc::set_handler(move || {
        let _ = tx.send(());
    });
    say(format!("shadelab explore: {link}"))?;
    let _ = std::io::stdout().flush();
    if a.open {
        // Best effort: no browser is not an error.
        let _ = std::process::Command::new("xdg-open")
            .arg(&link)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn();
    }
    if handler.is_ok() {
        let _ = rx.recv();
    } else {
        // Without a handler, Ctrl-C ends the process the default way.
        loop {
            std::thread::park();
        }
    }
    server.stop();
    Ok(())
}
