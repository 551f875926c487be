//! The `observer` process of a constellation (started by `herd run --record` or `--live`);
//! see [`herding_services::stage::observer`].

fn main() -> std::process::ExitCode {
    herding_services::process::stage_main(herding_services::stage::observer::run)
}
