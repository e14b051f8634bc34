//! `brooks`: the command line of the Brooks behavior-based robotics library, serving the
//! built-in tasks (the reference bat's foraging, nectar docking). A user's crate builds the
//! same command for its own task with `brooks_cli::App` (docs/tasks.md).

fn main() -> std::process::ExitCode {
    brooks_cli::App::new().run()
}
