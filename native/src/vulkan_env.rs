//! Mesa's Vulkan device-selection layer on a machine with no display session.
//!
//! Mesa ships an implicit Vulkan layer (`VK_LAYER_MESA_device_select`) that, when an instance is
//! created, asks the Wayland compositor which GPU is the default. With no `XDG_RUNTIME_DIR` (a
//! container, a CI runner, an SSH session without a login manager) libwayland prints
//! `error: XDG_RUNTIME_DIR is invalid or not set in the environment.` to stderr, twice, and the
//! command then succeeds: a line that reads like ergoscan's own errors on every `ergoscan render`.
//!
//! When there is no display at all (neither `WAYLAND_DISPLAY` nor `DISPLAY`) the layer has no
//! compositor or X server to ask, so [`quiet_headless_device_select`] turns it off
//! (`NODEVICE_SELECT=1`, the layer's own switch). Where the user steers the layer
//! (`MESA_VK_DEVICE_SELECT`, `DRI_PRIME`) or has a display or a runtime folder, nothing changes.
//! `WGPU_ADAPTER_NAME` picks the GPU either way (render/offscreen.rs).

/// The variables whose presence leaves the layer as it is.
const KEEP_IF_SET: [&str; 5] = [
    "NODEVICE_SELECT",
    "MESA_VK_DEVICE_SELECT",
    "DRI_PRIME",
    "WAYLAND_DISPLAY",
    "DISPLAY",
];

/// Whether the layer should be turned off, given a lookup of the environment.
#[cfg_attr(not(target_os = "linux"), allow(dead_code))]
fn should_disable(var: impl Fn(&str) -> Option<std::ffi::OsString>) -> bool {
    let set = |name: &str| var(name).is_some_and(|v| !v.is_empty());
    if KEEP_IF_SET.iter().any(|name| set(name)) {
        return false;
    }
    // a runtime folder that exists: libwayland is quiet (it finds no socket and says nothing)
    !var("XDG_RUNTIME_DIR")
        .filter(|v| !v.is_empty())
        .is_some_and(|dir| std::path::Path::new(&dir).is_dir())
}

/// Sets `NODEVICE_SELECT=1` on a machine without a display session (see the module comment).
/// Call it at the start of `main`, before any thread of the binary's own is started.
pub fn quiet_headless_device_select() {
    #[cfg(target_os = "linux")]
    if should_disable(|name| std::env::var_os(name)) {
        // SAFETY: called from `main` before the binary starts threads; OpenBLAS's workers, the
        // only other threads, were stopped just before (blas::stop_idle_threads) and read no
        // environment.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}

#[cfg(test)]
mod tests {
    use super::should_disable;
    use std::collections::HashMap;
    use std::ffi::OsString;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<OsString> {
        let map: HashMap<String, OsString> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), OsString::from(v)))
            .collect();
        move |name| map.get(name).cloned()
    }

    #[test]
    fn a_machine_without_display_or_runtime_folder_turns_the_layer_off() {
        assert!(should_disable(env(&[])));
        assert!(should_disable(env(&[("XDG_RUNTIME_DIR", "")])));
        assert!(should_disable(env(&[(
            "XDG_RUNTIME_DIR",
            "/no/such/folder"
        )])));
        // an empty DISPLAY is no display
        assert!(should_disable(env(&[("DISPLAY", "")])));
    }

    #[test]
    fn a_display_a_runtime_folder_or_the_users_choice_keeps_it() {
        let tmp = std::env::temp_dir();
        let tmp = tmp.to_str().expect("a UTF-8 temp folder");
        assert!(!should_disable(env(&[("XDG_RUNTIME_DIR", tmp)])));
        assert!(!should_disable(env(&[("DISPLAY", ":0")])));
        assert!(!should_disable(env(&[("WAYLAND_DISPLAY", "wayland-0")])));
        assert!(!should_disable(env(&[("DRI_PRIME", "1")])));
        assert!(!should_disable(env(&[(
            "MESA_VK_DEVICE_SELECT",
            "1002:67df"
        )])));
        assert!(!should_disable(env(&[("NODEVICE_SELECT", "0")])));
    }
}
