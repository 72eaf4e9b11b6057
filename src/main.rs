fn main() -> std::process::ExitCode {
    bto_sim::commands::main()
}
