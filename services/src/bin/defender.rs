//! The `defender` process of a constellation (started by `herd run`); see
//! [`herding_services::stage::defender`].

fn main() -> std::process::ExitCode {
    herding_services::process::stage_main(herding_services::stage::defender::run)
}
