//! The `shadelab` command-line tool.

mod cli;

use clap::Parser;
use shadelab::error::escape;

fn main() {
    // `shadelab` with no arguments at all is `shadelab compare`: the README's
    // first command renders the default scene.
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    let args = if args.len() == 1 {
        vec![args[0].clone(), "compare".into()]
    } else {
        args
    };
    let cli = match cli::commands::Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            if !e.use_stderr() {
                // --help and --version.
                let _ = e.print();
                std::process::exit(0);
            }
            // One line, as the contract asks: clap's first line is `error: …`.
            // It quotes the offending value raw, so escape it.
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("error: invalid arguments");
            eprintln!("{}", escape(first));
            std::process::exit(2);
        }
    };
    if let Err(e) = cli::commands::run(cli) {
        // One line: the context chain joined, skipping causes that the
        // message before already quotes (library errors embed their source).
        let mut line = String::new();
        for cause in e.chain() {
            let text = cause.to_string();
            if !line.contains(&text) {
                if !line.is_empty() {
                    line.push_str(": ");
                }
                line.push_str(&text);
            }
        }
        // Library errors escape what they quote, but the context added here
        // (output paths, say) does not: escape the whole line, which is
        // idempotent, so control characters from a file, a flag or a file
        // name never reach the terminal raw, and a newline cannot start a
        // second line.
        eprintln!("error: {}", escape(&line));
        std::process::exit(2);
    }
}
