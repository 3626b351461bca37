//! The speed-versus-error chart: each method's wall time (x) against its relative RMSE versus the path-traced
//! ground truth (y), both on log axes, one line per method through its sample counts, with the Pareto front
//! (the points no other point beats on both cost and error) drawn as a dashed staircase. One drawing (plotters)
//! on two backends: SVG, and RGB pixels for a PNG (text in the embedded Ubuntu Light font, so no system font is
//! needed).

use std::fmt::Write;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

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

/// Chart size, pixels: the plot, and the legend in a strip right of it (so it never hides a point).
pub const SIZE: (u32, u32) = (720 + LEGEND_WIDTH, 480);
/// Width of the legend strip, pixels.
const LEGEND_WIDTH: u32 = 250;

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

/// Everything drawing the chart can fail with, as text (a backend's error names what it could not do).
#[derive(Debug, thiserror::Error)]
#[error("drawing the chart: {0}")]
pub struct ChartError(String);

fn drawing<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> ChartError {
    ChartError(e.to_string())
}

/// Registers the embedded font plotters measures (both backends) and draws (the bitmap) text with, once.
fn font() -> Result<(), ChartError> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT)
            .map_err(|_| "the embedded font does not parse".to_string())
    })
    .clone()
    .map_err(ChartError)
}

/// Draws the chart on any plotters backend: log–log axes with a gridline per decade, a line and labelled dots
/// per method (labels: spp), the Pareto front as a dashed staircase, a legend beside the plot. Returns each
/// point's position on the backend, pixels from the top left.
fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    points: &[ChartPoint],
) -> Result<Vec<(i32, i32)>, ChartError>
where
    DB::ErrorType: 'static,
{
    let (xd, yd) = (
        decades(points.iter().map(|p| p.seconds)),
        decades(points.iter().map(|p| p.rel_rmse)),
    );
    root.fill(&WHITE).map_err(drawing)?;
    let (plot, side) = root.split_horizontally(SIZE.0 - LEGEND_WIDTH);
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(
            (10f64.powi(xd.0)..10f64.powi(xd.1)).log_scale(),
            (10f64.powi(yd.0)..10f64.powi(yd.1)).log_scale(),
        )
        .map_err(drawing)?;
    chart
        .configure_mesh()
        .x_desc("wall time (s)")
        .y_desc("relative RMSE vs path-traced reference")
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(drawing)?;
    let mut methods: Vec<&str> = Vec::new();
    for p in points {
        if !methods.contains(&p.method.as_str()) {
            methods.push(&p.method);
        }
    }
    let at = |p: &ChartPoint| (p.seconds.max(1e-12), p.rel_rmse.max(1e-12));
    for (k, method) in methods.iter().enumerate() {
        let colour = method_colour(k);
        let mine: Vec<&ChartPoint> = points.iter().filter(|p| p.method == *method).collect();
        chart
            .draw_series(LineSeries::new(mine.iter().map(|p| at(p)), colour.stroke_width(2)))
            .map_err(drawing)?;
        chart
            .draw_series(mine.iter().map(|p| {
                EmptyElement::at(at(p))
                    + Circle::new((0, 0), 4, colour.filled())
                    + Text::new(
                        p.spp.to_string(),
                        (6, -14),
                        ("sans-serif", 11).into_font().color(&colour),
                    )
            }))
            .map_err(drawing)?;
    }
    let front = pareto_front(points);
    let staircase: Vec<(f64, f64)> = front
        .windows(2)
        .flat_map(|w| {
            let (a, b) = (at(&points[w[0]]), at(&points[w[1]]));
            [a, (b.0, a.1), b]
        })
        .collect();
    chart
        .draw_series(DashedLineSeries::new(staircase, 5, 3, BLACK.stroke_width(1)))
        .map_err(drawing)?;
    draw_legend(&side, &methods)?;
    let positions = points.iter().map(|p| chart.backend_coord(&at(p))).collect();
    root.present().map_err(drawing)?;
    Ok(positions)
}

/// The colour of the `k`-th method drawn.
fn method_colour(k: usize) -> RGBAColor {
    Palette99::pick(k).to_rgba()
}

/// The legend in its strip: a line in its colour and the name per method (labels on the dots: spp), then the
/// dashed front.
fn draw_legend<DB: DrawingBackend>(side: &DrawingArea<DB, Shift>, methods: &[&str]) -> Result<(), ChartError>
where
    DB::ErrorType: 'static,
{
    const ROW: i32 = 16;
    let font = ("sans-serif", 12).into_font();
    let row = |k: usize| 40 + ROW * k as i32;
    side.draw(&Text::new("method (dot labels: spp)", (8, row(0) - ROW), font.clone()))
        .map_err(drawing)?;
    for (k, name) in methods.iter().enumerate() {
        let y = row(k) + 6;
        side.draw(&PathElement::new(
            vec![(8, y), (28, y)],
            method_colour(k).stroke_width(2),
        ))
        .map_err(drawing)?;
        side.draw(&Text::new(*name, (34, row(k)), font.clone()))
            .map_err(drawing)?;
    }
    let y = row(methods.len()) + 6;
    side.draw(&DashedPathElement::new(
        vec![(8, y), (28, y)],
        5,
        3,
        BLACK.stroke_width(1),
    ))
    .map_err(drawing)?;
    side.draw(&Text::new("Pareto front", (34, row(methods.len())), font))
        .map_err(drawing)?;
    Ok(())
}

/// The chart as SVG text ([`draw`]).
pub fn speed_error_svg(title: &str, points: &[ChartPoint]) -> Result<String, ChartError> {
    font()?; // plotters measures label sizes with it
    let mut svg = String::new();
    draw(
        SVGBackend::with_string(&mut svg, SIZE).into_drawing_area(),
        title,
        points,
    )?;
    Ok(svg)
}

/// A drawn chart: RGB8 pixels, row-major, [`SIZE`], and each point's pixel.
pub type ChartPixels = (Vec<u8>, Vec<(i32, i32)>);

/// The chart as pixels ([`draw`]).
pub fn speed_error_rgb(title: &str, points: &[ChartPoint]) -> Result<ChartPixels, ChartError> {
    font()?;
    let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    let positions = draw(
        BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area(),
        title,
        points,
    )?;
    Ok((rgb, positions))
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
        let svg = speed_error_svg("a <test>", &points).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("a &lt;test&gt;"), "{svg}");
        let (rgb, at) = speed_error_rgb("a <test>", &points).unwrap();
        let (w, h) = (SIZE.0 as i32, SIZE.1 as i32);
        for &(x, y) in &at {
            let plot_right = w - LEGEND_WIDTH as i32;
            assert!(
                x > 60 && x < plot_right && y > 0 && y < h - 40,
                "inside the plot, left of the legend: ({x}, {y})"
            );
            let i = 3 * (y * w + x) as usize;
            assert!(rgb[i..i + 3] != [255, 255, 255], "a dot is drawn at ({x}, {y})");
        }
        assert!(
            at[0].0 < at[1].0 && at[1].1 > at[0].1,
            "slower right, smaller error lower"
        );
        assert!(at[2].1 < at[3].1, "larger error higher");
        let text = rgb.chunks(3).filter(|p| p[0] < 80 && p[1] < 80 && p[2] < 80).count();
        assert!(
            text > 500,
            "axis labels and title are drawn in the bitmap: {text} dark pixels"
        );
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
        assert!(speed_error_svg("t", &points).unwrap().contains("Pareto front"));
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
