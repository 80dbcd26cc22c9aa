use clap::Parser;

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = match lightwave::app::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(), // --help, --version
        Err(e) => {
            // One line, like every other error: clap's first line names the flag and value.
            let text = e.to_string();
            eprintln!("{} (see --help)", text.lines().next().unwrap_or("error: bad arguments").trim_end());
            std::process::exit(2);
        }
    };
    if let Err(e) = lightwave::app::run(cli) {
        eprintln!("error: {}", e.message());
        std::process::exit(e.exit_code());
    }
}
