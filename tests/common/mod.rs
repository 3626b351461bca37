//! What several test binaries share (each uses part of it).
#![allow(dead_code)]

use std::path::PathBuf;

/// `name` in a scratch folder of this test process, `binary` telling the binaries apart.
pub fn scratch(binary: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hair-lookdev-{binary}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// True when a Vulkan driver is installed; otherwise the test skips loudly, or fails under CI's
/// `HAIR_LOOKDEV_REQUIRE_GPU=1`.
pub fn have_adapter(test: &str) -> bool {
    if hair_lookdev::render::headless::vulkan_driver_installed() {
        return true;
    }
    assert!(
        std::env::var("HAIR_LOOKDEV_REQUIRE_GPU").is_err(),
        "{test}: no Vulkan driver, and HAIR_LOOKDEV_REQUIRE_GPU is set"
    );
    eprintln!("\n!!!!! SKIPPED {test}: no Vulkan driver installed (apt-get install mesa-vulkan-drivers) !!!!!\n");
    false
}
