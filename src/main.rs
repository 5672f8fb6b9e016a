//! The `shadelab` command-line tool.

mod cli;

use clap::Parser;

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
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("error: invalid arguments");
            eprintln!("{first}");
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
        eprintln!("error: {}", line.replace('\n', " "));
        std::process::exit(2);
    }
}
