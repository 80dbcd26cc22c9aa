//! `lightwave bench` (being written).
#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    #[command(flatten)]
    pub gather: super::bench_gather::GatherBenchArgs,
}

pub fn run(args: &BenchArgs) -> Result<(), super::AppError> {
    super::bench_gather::run(&args.gather)
}
