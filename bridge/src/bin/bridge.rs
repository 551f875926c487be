//! The bridge process of one host of a constellation spread over several (`[[host]]`),
//! started by `herd run --host NAME`.

fn main() -> std::process::ExitCode {
    herding_services::process::stage_main(herding_bridge::process::run)
}
