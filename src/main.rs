//! The `shadelab` command-line tool.

mod cli;

use clap::Parser;

fn main() {
    let cli = match cli::commands::Cli::try_parse() {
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
        // `{:#}` joins the context chain into one line.
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
