//! The speed-versus-error chart: each method's wall time (x) against its relative RMSE versus the path-traced
//! ground truth (y), both on log axes, one line per method through its sample counts, as a standalone SVG,
//! with the Pareto front (the points no other point beats on both cost and error) drawn as a dashed staircase.

use std::fmt::Write;

/// One measured render.
#[derive(Clone, Debug, PartialEq)]
pub struct ChartPoint {
    /// Method name (one line per name).
    pub method: String,
    /// Samples per pixel.
    pub spp: u32,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Relative RMSE against the reference (`metrics::Metrics::rel_rmse_overall`).
    pub rel_rmse: f64,
    /// Signed bias against the reference.
    pub bias: f64,
}

const WIDTH: f64 = 720.0;
const HEIGHT: f64 = 480.0;
const MARGIN: (f64, f64, f64, f64) = (70.0, 20.0, 30.0, 50.0); // left, right, top, bottom
const COLOURS: [&str; 10] = [
    "#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
];

/// Indices of the Pareto front, fastest first: the points that no other point matches or beats on both wall
/// time and relative RMSE while beating it on one.
pub fn pareto_front(points: &[ChartPoint]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| {
        let (a, b) = (&points[a], &points[b]);
        a.seconds.total_cmp(&b.seconds).then(a.rel_rmse.total_cmp(&b.rel_rmse))
    });
    let mut best = f64::INFINITY;
    order.retain(|&k| {
        let keep = points[k].rel_rmse < best;
        best = best.min(points[k].rel_rmse);
        keep
    });
    order
}

/// The suite's points from each scene's: one per method and sample count measured on every scene, its time
/// the sum over the scenes, its error the worst scene's (a method's figure is its worst scene) and its bias
/// that scene's.
pub fn suite_points(scenes: &[Vec<ChartPoint>]) -> Vec<ChartPoint> {
    let Some(first) = scenes.first() else {
        return Vec::new();
    };
    first
        .iter()
        .filter_map(|p| {
            let same: Vec<&ChartPoint> = scenes
                .iter()
                .map(|s| s.iter().find(|q| q.method == p.method && q.spp == p.spp))
                .collect::<Option<_>>()?;
            let worst = same.iter().max_by(|a, b| a.rel_rmse.total_cmp(&b.rel_rmse))?;
            Some(ChartPoint {
                method: p.method.clone(),
                spp: p.spp,
                seconds: same.iter().map(|q| q.seconds).sum(),
                rel_rmse: worst.rel_rmse,
                bias: worst.bias,
            })
        })
        .collect()
}

/// Decades [10^lo, 10^hi] covering every value (> 0).
fn decades(values: impl Iterator<Item = f64>) -> (i32, i32) {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (0, 1);
    }
    let (lo, hi) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    (lo, hi.max(lo + 1))
}

/// The chart as SVG text: log–log axes with a gridline per decade, a polyline and labelled dots per method.
pub fn speed_error_svg(title: &str, points: &[ChartPoint]) -> String {
    let (xd, yd) = (
        decades(points.iter().map(|p| p.seconds)),
        decades(points.iter().map(|p| p.rel_rmse)),
    );
    let (l, r, t, b) = MARGIN;
    let x = |s: f64| l + (s.max(1e-12).log10() - xd.0 as f64) / (xd.1 - xd.0) as f64 * (WIDTH - l - r);
    let y = |e: f64| HEIGHT - b - (e.max(1e-12).log10() - yd.0 as f64) / (yd.1 - yd.0) as f64 * (HEIGHT - t - b);
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(
        svg,
        r#"<rect width="100%" height="100%" fill="white"/><text x="{l}" y="18" font-size="14">{}</text>"#,
        escape(title)
    );
    for d in xd.0..=xd.1 {
        let px = x(10f64.powi(d));
        let _ = writeln!(
            svg,
            r##"<line x1="{px:.1}" y1="{t}" x2="{px:.1}" y2="{:.1}" stroke="#ddd"/><text x="{px:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            HEIGHT - b,
            HEIGHT - b + 16.0,
            tick(d)
        );
    }
    for d in yd.0..=yd.1 {
        let py = y(10f64.powi(d));
        let _ = writeln!(
            svg,
            r##"<line x1="{l}" y1="{py:.1}" x2="{:.1}" y2="{py:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
            WIDTH - r,
            l - 6.0,
            py + 4.0,
            tick(d)
        );
    }
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">wall time (s)</text>"#,
        0.5 * (l + WIDTH - r),
        HEIGHT - 12.0
    );
    let _ = writeln!(
        svg,
        r#"<text transform="translate(16 {:.1}) rotate(-90)" text-anchor="middle">relative RMSE vs path-traced reference</text>"#,
        0.5 * (t + HEIGHT - b)
    );
    let mut methods: Vec<&str> = Vec::new();
    for p in points {
        if !methods.contains(&p.method.as_str()) {
            methods.push(&p.method);
        }
    }
    for (k, method) in methods.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let mine: Vec<&ChartPoint> = points.iter().filter(|p| p.method == *method).collect();
        let line: Vec<String> = mine
            .iter()
            .map(|p| format!("{:.1},{:.1}", x(p.seconds), y(p.rel_rmse)))
            .collect();
        let _ = writeln!(
            svg,
            r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"/>"#,
            line.join(" ")
        );
        for p in &mine {
            let (px, py) = (x(p.seconds), y(p.rel_rmse));
            let _ = writeln!(
                svg,
                r#"<circle cx="{px:.1}" cy="{py:.1}" r="4" fill="{colour}"/><text x="{:.1}" y="{:.1}" fill="{colour}">{}</text>"#,
                px + 6.0,
                py - 6.0,
                p.spp
            );
        }
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" fill="{colour}">{} (labels: spp)</text>"#,
            WIDTH - r - 170.0,
            t + 16.0 * (k + 1) as f64,
            escape(method)
        );
    }
    let front: Vec<String> = pareto_front(points)
        .windows(2)
        .flat_map(|w| {
            let (a, b) = (&points[w[0]], &points[w[1]]);
            [
                format!("{:.1},{:.1}", x(a.seconds), y(a.rel_rmse)),
                format!("{:.1},{:.1}", x(b.seconds), y(a.rel_rmse)),
                format!("{:.1},{:.1}", x(b.seconds), y(b.rel_rmse)),
            ]
        })
        .collect();
    let _ = writeln!(
        svg,
        r#"<polyline class="pareto" points="{}" fill="none" stroke="black" stroke-dasharray="5 3"/><text x="{:.1}" y="{:.1}">Pareto front (dashed)</text>"#,
        front.join(" "),
        WIDTH - r - 170.0,
        t + 16.0 * (methods.len() + 1) as f64
    );
    svg.push_str("</svg>\n");
    svg
}

fn tick(decade: i32) -> String {
    let v = 10f64.powi(decade);
    if decade >= 0 {
        format!("{v:.0}")
    } else {
        format!("{v:.*}", (-decade) as usize)
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The points as CSV: `method,spp,seconds,rel_rmse,bias,pareto` (`pareto` 1 on the front).
pub fn points_csv(points: &[ChartPoint]) -> String {
    let front = pareto_front(points);
    let mut csv = String::from("method,spp,seconds,rel_rmse,bias,pareto\n");
    for (k, p) in points.iter().enumerate() {
        let _ = writeln!(
            csv,
            "{},{},{:.4},{:.5},{:+.5},{}",
            p.method,
            p.spp,
            p.seconds,
            p.rel_rmse,
            p.bias,
            u8::from(front.contains(&k))
        );
    }
    csv
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_land_inside_the_plot_in_order() {
        let p = |method: &str, spp, seconds, rel_rmse| ChartPoint {
            method: method.into(),
            spp,
            seconds,
            rel_rmse,
            bias: 0.0,
        };
        let points = [
            p("dual", 1, 0.05, 0.3),
            p("dual", 16, 0.8, 0.21),
            p("path", 4, 2.0, 1.2),
            p("path", 64, 30.0, 0.3),
        ];
        let svg = speed_error_svg("a <test>", &points);
        assert!(
            svg.starts_with("<svg") && svg.contains("a &lt;test&gt;") && svg.matches("<polyline points=").count() == 2
        );
        let circles: Vec<(f64, f64)> = svg
            .lines()
            .filter_map(|l| l.strip_prefix("<circle cx=\""))
            .map(|l| {
                let mut n = l.split('"');
                let cx = n.next().unwrap().parse().unwrap();
                let cy = n.nth(1).unwrap().parse().unwrap();
                (cx, cy)
            })
            .collect();
        assert_eq!(circles.len(), 4);
        for &(cx, cy) in &circles {
            assert!((MARGIN.0..=WIDTH - MARGIN.1).contains(&cx) && (MARGIN.2..=HEIGHT - MARGIN.3).contains(&cy));
        }
        assert!(
            circles[0].0 < circles[1].0 && circles[1].1 > circles[0].1 - 1e-9,
            "slower right, smaller error lower"
        );
        assert!(circles[2].1 < circles[3].1, "larger error higher");
        assert_eq!(points_csv(&points).lines().count(), 5);
    }

    fn point(method: &str, spp: u32, seconds: f64, rel_rmse: f64) -> ChartPoint {
        ChartPoint {
            method: method.into(),
            spp,
            seconds,
            rel_rmse,
            bias: -rel_rmse,
        }
    }

    #[test]
    fn pareto_front_keeps_only_undominated_points_fastest_first() {
        let points = [
            point("a", 1, 1.0, 0.5),
            point("a", 4, 4.0, 0.2),
            point("b", 1, 2.0, 0.6),  // slower and worse than a/1
            point("b", 4, 0.5, 0.9),  // fastest
            point("c", 1, 4.0, 0.25), // as slow as a/4, worse
            point("c", 4, 9.0, 0.1),
        ];
        assert_eq!(pareto_front(&points), vec![3, 0, 1, 5]);
        let csv = points_csv(&points);
        let flags: Vec<&str> = csv.lines().skip(1).map(|l| l.rsplit(',').next().unwrap()).collect();
        assert_eq!(flags, ["1", "1", "0", "1", "0", "1"]);
        assert_eq!(speed_error_svg("t", &points).matches("class=\"pareto\"").count(), 1);
    }

    #[test]
    fn suite_points_sum_the_time_and_take_the_worst_scene() {
        let scenes = [
            vec![point("dual", 4, 1.0, 0.2), point("path", 4, 3.0, 0.9)],
            vec![point("dual", 4, 2.0, 0.3), point("single", 4, 1.0, 0.5)],
        ];
        let suite = suite_points(&scenes);
        assert_eq!(suite.len(), 1, "only what every scene measured");
        assert_eq!((suite[0].seconds, suite[0].rel_rmse, suite[0].bias), (3.0, 0.3, -0.3));
    }
}
