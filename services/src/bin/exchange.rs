//! The `exchange` process of a constellation whose estimates are relayed (started by
//! `herd run`); see [`herding_services::stage::exchange`].

fn main() -> std::process::ExitCode {
    herding_services::process::stage_main(herding_services::stage::exchange::run)
}
