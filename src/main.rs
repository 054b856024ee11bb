fn main() -> std::process::ExitCode {
    sable::cli::main()
}
