fn main() -> std::process::ExitCode {
    // Mesa's implicit device-selection layer probes for a Wayland display and prints an error on
    // a headless machine; sable picks its adapter itself (SABLE_ADAPTER), so it is switched off
    // unless the user steers it. Set before any thread starts.
    if std::env::var_os("MESA_VK_DEVICE_SELECT").is_none() && std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    sable::cli::main()
}
