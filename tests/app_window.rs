//! The lookdev window under Xvfb: it opens, shows the panel and, right of it, the hair on its head, a slider change (through the panel's
//! own commit path) alters the image, the Reference view path traces the view, reports the real-time
//! image's error and flips to it, and Auto plans the view. Skips loudly without Xvfb or Vulkan, unless CI requires it.

use std::path::Path;
use std::process::{Child, Command};

fn required() -> bool {
    std::env::var("HAIR_LOOKDEV_REQUIRE_GPU").is_ok()
}

fn skip(why: &str) {
    assert!(!required(), "app_window: {why}, and HAIR_LOOKDEV_REQUIRE_GPU is set");
    eprintln!("\n!!!!! SKIPPED app_window: {why} !!!!!\n");
}

/// Seconds the window self-test may take before it counts as stuck.
const TIMEOUT_S: u64 = 600;

struct Xvfb(Child);
impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn load(path: &Path) -> image::RgbaImage {
    image::load_from_memory(&std::fs::read(path).unwrap())
        .unwrap()
        .to_rgba8()
}

#[test]
fn window_opens_shows_panel_and_hair_and_a_slider_change_alters_the_image() {
    if !hair_lookdev::render::headless::vulkan_driver_installed() {
        return skip("no Vulkan driver (apt-get install mesa-vulkan-drivers)");
    }
    let display = format!(":{}", 90 + std::process::id() % 9);
    let Ok(xvfb) = Command::new("Xvfb")
        .args([display.as_str(), "-screen", "0", "1024x768x24", "-nolisten", "tcp"])
        .spawn()
    else {
        return skip("no Xvfb (apt-get install xvfb)");
    };
    let _xvfb = Xvfb(xvfb);
    std::thread::sleep(std::time::Duration::from_secs(2));
    let dir = std::env::temp_dir().join(format!("hair-lookdev-window-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (before, after, reference) = (dir.join("before.png"), dir.join("after.png"), dir.join("reference.png"));
    let scene = hair_lookdev::package_dir().join("tests/scenes/small_window.scene.ron");
    let mut app = Command::new(env!("CARGO_BIN_EXE_hair-lookdev"))
        .args([
            "gui",
            "--scene",
            scene.to_str().unwrap(),
            "--screenshot-test",
            before.to_str().unwrap(),
            after.to_str().unwrap(),
            reference.to_str().unwrap(),
        ])
        .env("DISPLAY", &display)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // A stuck app fails the test instead of hanging CI (the self-test takes 1–4 minutes on lavapipe here).
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(TIMEOUT_S);
    let status = loop {
        if let Some(status) = app.try_wait().unwrap() {
            break status;
        }
        if std::time::Instant::now() > deadline {
            let _ = app.kill();
            let _ = app.wait();
            panic!("the app did not exit within {TIMEOUT_S} s");
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    };
    let mut stdout = String::new();
    std::io::Read::read_to_string(&mut app.stdout.take().unwrap(), &mut stdout).unwrap();
    assert!(status.success(), "the app exits cleanly");
    let (a, b) = (load(&before), load(&after));
    assert_eq!(a.dimensions(), b.dimensions());
    // Where the app says the hair camera draws (right of the panel) and where the head falls.
    let numbers = |tag: &str| -> Vec<f32> {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(tag))
            .unwrap_or_else(|| panic!("no {tag:?} line in the app's output:\n{stdout}"));
        line[tag.len()..]
            .split_whitespace()
            .map(|w| w.parse().unwrap())
            .collect()
    };
    let [x0, y0, w, h] = numbers("view:")[..] else {
        panic!("view: x y w h")
    };
    assert!(
        x0 >= 200.0 && y0 == 0.0 && x0 + w == a.width() as f32 && h == a.height() as f32,
        "the view fills the window right of the panel: {x0} {y0} {w} {h}"
    );
    // The panel (left of the view) carries text and widgets: far from a flat fill.
    let panel: Vec<u8> = a
        .enumerate_pixels()
        .filter(|(x, _, _)| (*x as f32) < x0)
        .map(|(_, _, p)| p[0])
        .collect();
    let distinct = panel.iter().copied().collect::<std::collections::BTreeSet<u8>>().len();
    assert!(distinct > 20, "panel shows widgets: {distinct} grey levels");
    // The hair: the view differs from the background, and changes with the slider.
    let brightness = |p: &image::Rgba<u8>| p[0] as f32 + p[1] as f32 + p[2] as f32;
    let view = |img: &image::RgbaImage| -> Vec<f32> {
        img.enumerate_pixels()
            .filter(|(x, _, _)| *x as f32 >= x0)
            .map(|(_, _, p)| brightness(p))
            .collect()
    };
    let (va, vb) = (view(&a), view(&b));
    let bg = va[0];
    let hair = va.iter().filter(|v| (**v - bg).abs() > 30.0).count();
    assert!(
        hair > va.len() / 20,
        "hair covers the view: {hair} of {} pixels",
        va.len()
    );
    // The head shows through the sparse groom as lit skin: within half its radius nearly every pixel is lit
    // and brighter than the hair on average (without the head about half of them are background, darker than
    // the hair).
    let [hx, hy, hr] = numbers("head:")[..] else {
        panic!("head: x y r")
    };
    let disc: Vec<f32> = a
        .enumerate_pixels()
        .filter(|(x, y, _)| (*x as f32 - hx).hypot(*y as f32 - hy) < 0.5 * hr)
        .map(|(_, _, p)| brightness(p))
        .collect();
    let lit = disc.iter().filter(|v| (**v - bg).abs() > 30.0).count() as f32 / disc.len().max(1) as f32;
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len().max(1) as f32;
    let hair_mean = mean(
        &va.iter()
            .copied()
            .filter(|v| (*v - bg).abs() > 30.0)
            .collect::<Vec<_>>(),
    );
    assert!(
        disc.len() > 100 && lit > 0.85 && mean(&disc) > 1.1 * hair_mean,
        "the head is seen: {} pixels, {lit} lit, brightness {} against the hair's {hair_mean}",
        disc.len(),
        mean(&disc)
    );
    // The whole panel is reachable: at this window size its content is taller than what shows, and scrolled to
    // its end the last line (the stats) lies inside the visible part.
    let [top, bottom, content, last_top, last_bottom] = numbers("panel:")[..] else {
        panic!("panel: top bottom content last_top last_bottom")
    };
    eprintln!(
        "panel: visible {top}–{bottom}, content {content}, scrolled to the end the last line at {last_top}–{last_bottom}"
    );
    assert!(
        content > bottom - top && last_top >= top - 0.5 && last_bottom <= bottom + 0.5,
        "scrolled to the end, the last line shows: visible {top}–{bottom}, content {content}, last line {last_top}–{last_bottom}"
    );
    let changed = va.iter().zip(&vb).filter(|(x, y)| (**x - **y).abs() > 6.0).count();
    assert!(
        changed > hair / 20,
        "the β change alters the image: {changed} pixels changed"
    );
    // The Reference view: its error line, with finite numbers of a sane size, and the flipped image shows hair
    // where the real-time one does, about as bright, but not the same pixels.
    let line = stdout
        .lines()
        .find(|l| l.starts_with("reference view:"))
        .unwrap_or_else(|| panic!("no reference-view line in the app's output:\n{stdout}"));
    eprintln!("{line}");
    let numbers: Vec<f32> = line.split([' ', ',']).filter_map(|w| w.parse::<f32>().ok()).collect();
    let [_spp, bias, block] = numbers[..] else {
        panic!("no error in {line:?}");
    };
    assert!(bias.abs() < 0.5 && block.is_finite() && block < 1.5, "{line}");
    let vr = view(&load(&reference));
    let bright = |v: &[f32]| v.iter().map(|x| (x - bg).abs()).sum::<f32>() / v.len() as f32;
    let (rt, pt) = (bright(&vb), bright(&vr));
    assert!(
        pt > 0.5 * rt && pt < 2.0 * rt,
        "reference {pt} vs real-time {rt} away from the background"
    );
    let flipped = vb.iter().zip(&vr).filter(|(x, y)| (**x - **y).abs() > 6.0).count();
    assert!(
        flipped > hair / 20,
        "the flip shows another image: {flipped} pixels differ"
    );
}

/// `gui --scene` with a missing file fails before any window opens: non-zero exit, the path named on stderr.
#[test]
fn gui_with_a_missing_scene_fails_naming_it() {
    let missing = std::env::temp_dir().join("hair-lookdev-no-such-dir/nowhere.scene.ron");
    let out = Command::new(env!("CARGO_BIN_EXE_hair-lookdev"))
        .args(["gui", "--scene"])
        .arg(&missing)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "exit {:?}", out.status);
    assert!(stderr.contains("nowhere.scene.ron"), "{stderr}");
}
