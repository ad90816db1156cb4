fn main() -> std::process::ExitCode {
    rheosweep::cli::main()
}
