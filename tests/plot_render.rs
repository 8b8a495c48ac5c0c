//! The replay's SVG plot opened in a real renderer (resvg): it renders,
//! and shows what it should: the 95 % band, the land-now limit, and the
//! payload warning and LAND NOW lines of a pick-up flight, each in the
//! legend.

use std::path::Path;
use std::process::Command;

fn massest(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_massest"))
        .args(args)
        .env_remove("MASSEST__ALERTS__MAX_MASS_KG")
        .output()
        .expect("run massest");
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Opaque pixels whose (r, g, b) pass `hue`.
fn count(p: &resvg::tiny_skia::Pixmap, hue: impl Fn(i16, i16, i16) -> bool) -> usize {
    p.pixels()
        .iter()
        .map(|c| c.demultiply())
        .filter(|c| c.alpha() > 200)
        .filter(|c| {
            hue(
                i16::from(c.red()),
                i16::from(c.green()),
                i16::from(c.blue()),
            )
        })
        .count()
}

#[test]
fn the_plot_renders_and_shows_the_band_limit_and_alerts() {
    let d = std::env::temp_dir().join(format!("massest-plot-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = |n: &str| d.join(n).display().to_string();
    // a reference flight and a pick-up flight, both axes
    let sim = |out: &str, extra: &[&str]| {
        let mut args = vec![
            "simulate", "--mass", "0.455", "--axes", "both", "--out", out,
        ];
        args.extend_from_slice(extra);
        massest(&args);
    };
    sim(&p("ref.tlog"), &[]);
    massest(&[
        "calibrate",
        "--flight",
        &format!("{}:0.455", p("ref.tlog")),
        "--out",
        &p("cal.json"),
    ]);
    let pick = [
        "--seed",
        "2",
        "--duration",
        "60",
        "--payload-at",
        "25",
        "--payload-kg",
        "0.127",
    ];
    sim(&p("pick.tlog"), &pick);
    massest(&[
        "replay",
        &p("pick.tlog"),
        "--calibration",
        &p("cal.json"),
        "--plot",
        &p("pick.svg"),
    ]);
    let svg = std::fs::read_to_string(Path::new(&p("pick.svg"))).unwrap();
    for label in [
        "95 % band",
        "land-now limit 0.55 kg",
        "payload warning",
        "LAND NOW alert",
    ] {
        assert!(svg.contains(label), "legend entry {label:?} missing");
    }

    let tree = resvg::usvg::Tree::from_str(&svg, &resvg::usvg::Options::default())
        .expect("the SVG parses");
    let size = tree.size().to_int_size();
    assert!(size.width() >= 500 && size.height() >= 200, "{size:?}");
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).unwrap();
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    let white = count(&pixmap, |r, g, b| r == 255 && g == 255 && b == 255);
    let total = (size.width() * size.height()) as usize;
    assert!(
        white < total * 98 / 100,
        "almost blank: {white} of {total} white"
    );
    // lines are anti-aliased: a hue, not an exact colour
    // the band: blue at 15 % over white
    let band = count(&pixmap, |r, g, b| {
        b == 255 && (200..235).contains(&r) && (r - g).abs() < 8
    });
    assert!(band > 2000, "no band: {band}");
    // the IV mass line (blue), the LAND NOW lines and the limit (red), the warning (orange)
    let blue = count(&pixmap, |r, g, b| b > 200 && r < 120 && g < 120);
    assert!(blue > 500, "no mass line: {blue}");
    let red = count(&pixmap, |r, g, b| {
        r > 200 && r - g > 60 && (g - b).abs() < 30
    });
    assert!(red > 600, "no red (LAND NOW, limit): {red}");
    let orange = count(&pixmap, |r, g, b| {
        r > 200 && g > 110 && g - b > 60 && r - g > 40
    });
    assert!(orange > 100, "no orange (payload warning): {orange}");
    std::fs::remove_dir_all(&d).ok();
}
