fn main() -> std::process::ExitCode {
    bto_sim::cli::main()
}
