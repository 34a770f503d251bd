//! Scatter plots of `gaswarm scale`'s runs, drawn with plotters' SVG backend (text as SVG
//! `<text>`, so no system font is needed): one point per field run against its free cells
//! on a log axis, one colour per UAV count, the median per field size as a larger ring
//! joined to the next size's, labelled ticks and gridlines, a legend and axis titles.

use anyhow::{Result, anyhow};
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// One field run: its field size, UAV count, free cells and the plotted value.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Run {
    pub size: usize,
    pub n_uavs: usize,
    pub n_free: usize,
    pub value: f64,
}

/// How the value axis is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Scale {
    /// Logarithmic, for positive values spanning decades (times); smaller values are drawn
    /// at the axis's floor.
    Log,
    /// Linear from zero, for values that may be zero (gaps).
    Linear,
}

/// What one figure shows.
pub(crate) struct Figure<'a> {
    pub title: &'a str,
    pub y_title: &'a str,
    pub scale: Scale,
}

/// Radius of a field run's point, in pixels.
pub(crate) const POINT_RADIUS: u32 = 3;
/// Radius of a median's ring, in pixels.
pub(crate) const MEDIAN_RADIUS: u32 = 6;

const WIDTH: u32 = 800;
const HEIGHT: u32 = 520;
/// The smallest value a log axis shows (a run faster than a millisecond sits on it).
const LOG_FLOOR: f64 = 1e-3;

/// Colours by the UAV count's place in `uav_counts` (a colour-blind-safe palette).
const COLOURS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// The figure as an SVG document: per UAV count in `uav_counts`, a point per run and a
/// ring per field size at the median free cells and median value of its runs, the rings
/// joined in size order.
pub(crate) fn scatter(runs: &[Run], uav_counts: &[usize], figure: &Figure<'_>) -> Result<String> {
    let cells: Vec<f64> = runs.iter().map(|r| r.n_free.max(1) as f64).collect();
    let x = log_axis(&cells);
    let values: Vec<f64> = runs.iter().map(|r| shown(r.value, figure.scale)).collect();
    match figure.scale {
        Scale::Log => {
            let y = log_axis(&values);
            let coord = (y.low..y.high)
                .log_scale()
                .with_key_points(y.major)
                .with_light_points(y.minor);
            draw(runs, uav_counts, figure, x, coord)
        }
        Scale::Linear => {
            let y = linear_axis(&values);
            // plotters picks round ticks on a linear axis itself; one minor line between.
            draw(
                runs,
                uav_counts,
                figure,
                x,
                RangedCoordf64::from(y.low..y.high),
            )
        }
    }
}

/// The value where the axis draws it.
fn shown(value: f64, scale: Scale) -> f64 {
    match scale {
        Scale::Log => value.max(LOG_FLOOR),
        Scale::Linear => value,
    }
}

/// An axis: its range, the labelled ticks (with major gridlines) and the minor gridlines.
struct Axis {
    low: f64,
    high: f64,
    major: Vec<f64>,
    minor: Vec<f64>,
}

/// A log axis over `values` with some room either side: ticks at 1, 2 and 5 times the powers
/// of ten (every integer multiple when that gives fewer than three), minor gridlines at the
/// other integer multiples.
fn log_axis(values: &[f64]) -> Axis {
    let (min, max) = extent(values, 1.0);
    let (low, high) = (min / 1.4, max * 1.4);
    let mut major = Vec::new();
    let mut minor = Vec::new();
    let mut every = Vec::new();
    let mut decade = 10f64.powf(low.log10().floor());
    while decade <= high {
        for m in 1..10 {
            let v = f64::from(m) * decade;
            if (low..=high).contains(&v) {
                every.push(v);
                if [1, 2, 5].contains(&m) {
                    major.push(v);
                } else {
                    minor.push(v);
                }
            }
        }
        decade *= 10.0;
    }
    if major.len() < 3 {
        (major, minor) = (every, Vec::new());
    }
    Axis {
        low,
        high,
        major,
        minor,
    }
}

/// A linear axis from zero (or below, for negative values) over `values`: five to ten
/// labelled ticks at a step of 1, 2 or 5 times a power of ten, minor gridlines halfway.
fn linear_axis(values: &[f64]) -> Axis {
    let (min, max) = extent(values, 0.0);
    let (min, max) = (min.min(0.0), max.max(1.0));
    let raw = (max - min) / 6.0;
    let power = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * power)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * power);
    let low = (min / step).floor() * step;
    // Headroom above the highest point for the legend in the upper left.
    let high = (max * 1.3 / step).ceil() * step;
    let ticks = ((high - low) / step).floor() as usize;
    let major = (0..=ticks).map(|i| low + i as f64 * step).collect();
    let minor = (0..ticks).map(|i| low + (i as f64 + 0.5) * step).collect();
    Axis {
        low,
        high,
        major,
        minor,
    }
}

/// The smallest and largest of the finite positive (for a log axis, `floor` > 0) values,
/// or a unit range around 1 when there are none.
fn extent(values: &[f64], floor: f64) -> (f64, f64) {
    let kept = values
        .iter()
        .copied()
        .filter(|v| v.is_finite() && (floor == 0.0 || *v > 0.0));
    let (min, max) = kept.fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if min > max {
        (1.0, 1.0 * (1.0 + floor))
    } else if min == max && floor > 0.0 {
        (min / 2.0, max * 2.0)
    } else {
        (min, max)
    }
}

/// A tick label: whole numbers with thousands separators, else up to three significant
/// digits.
pub(crate) fn label(value: f64) -> String {
    if value.abs() >= 1.0 && (value - value.round()).abs() < 1e-9 {
        let digits = format!("{}", value.abs().round() as u64);
        let mut grouped = String::new();
        for (i, c) in digits.chars().enumerate() {
            if i > 0 && (digits.len() - i) % 3 == 0 {
                grouped.push(',');
            }
            grouped.push(c);
        }
        if value < 0.0 {
            grouped.insert(0, '-');
        }
        grouped
    } else if value == 0.0 {
        "0".to_owned()
    } else {
        let text = format!("{value:.3}");
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

/// The median of `values` (the mean of the middle two for an even count).
fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

fn draw<Y>(
    runs: &[Run],
    uav_counts: &[usize],
    figure: &Figure<'_>,
    x: Axis,
    y_coord: Y,
) -> Result<String>
where
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (WIDTH, HEIGHT)).into_drawing_area();
        let fail = |e: &dyn std::fmt::Display| anyhow!("cannot draw the plot: {e}");
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let x_coord = (x.low..x.high)
            .log_scale()
            .with_key_points(x.major)
            .with_light_points(x.minor);
        let mut chart = ChartBuilder::on(&root)
            .caption(figure.title, ("sans-serif", 18))
            .margin(14)
            .x_label_area_size(52)
            .y_label_area_size(72)
            .build_cartesian_2d(x_coord, y_coord)
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc("free cells (log scale)")
            .y_desc(figure.y_title)
            .x_label_formatter(&|v| label(*v))
            .y_label_formatter(&|v| label(*v))
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .y_labels(10)
            .y_max_light_lines(1)
            .bold_line_style(BLACK.mix(0.25))
            .light_line_style(BLACK.mix(0.08))
            .draw()
            .map_err(|e| fail(&e))?;
        for (idx, &n_uavs) in uav_counts.iter().enumerate() {
            let colour = COLOURS[idx % COLOURS.len()];
            let group: Vec<&Run> = runs.iter().filter(|r| r.n_uavs == n_uavs).collect();
            chart
                .draw_series(group.iter().map(|r| {
                    Circle::new(
                        (r.n_free.max(1) as f64, shown(r.value, figure.scale)),
                        POINT_RADIUS,
                        colour.mix(0.7).filled(),
                    )
                }))
                .map_err(|e| fail(&e))?
                .label(format!("{n_uavs} UAVs"))
                .legend(move |(px, py)| {
                    Circle::new((px + 10, py), POINT_RADIUS, colour.mix(0.7).filled())
                });
            let mut sizes: Vec<usize> = group.iter().map(|r| r.size).collect();
            sizes.sort_unstable();
            sizes.dedup();
            let medians: Vec<(f64, f64)> = sizes
                .iter()
                .map(|&size| {
                    let runs = group.iter().filter(|r| r.size == size);
                    let mut cells: Vec<f64> =
                        runs.clone().map(|r| r.n_free.max(1) as f64).collect();
                    let mut values: Vec<f64> = runs.map(|r| shown(r.value, figure.scale)).collect();
                    (median(&mut cells), median(&mut values))
                })
                .collect();
            chart
                .draw_series(LineSeries::new(
                    medians.iter().copied(),
                    colour.stroke_width(1),
                ))
                .map_err(|e| fail(&e))?;
            chart
                .draw_series(
                    medians
                        .iter()
                        .map(|&m| Circle::new(m, MEDIAN_RADIUS, colour.stroke_width(2))),
                )
                .map_err(|e| fail(&e))?;
        }
        // The legend's key for the rings, in black.
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), u32>>())
            .map_err(|e| fail(&e))?
            .label("median per field size")
            .legend(|(px, py)| Circle::new((px + 10, py), MEDIAN_RADIUS, BLACK.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))?;
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs over three field sizes, two UAV counts and three fields each, with times
    /// spanning decades and gaps from zero.
    fn runs(value: impl Fn(usize, usize, usize) -> f64) -> Vec<Run> {
        let mut runs = Vec::new();
        for (s, size) in [32usize, 64, 128].into_iter().enumerate() {
            for n_uavs in [4, 8] {
                for field in 0..3 {
                    runs.push(Run {
                        size,
                        n_uavs,
                        n_free: size * size * (7 + field) / 10,
                        value: value(s, n_uavs, field),
                    });
                }
            }
        }
        runs
    }

    fn circles(doc: &roxmltree::Document<'_>, radius: u32) -> usize {
        let r = radius.to_string();
        doc.descendants()
            .filter(|n| n.has_tag_name("circle") && n.attribute("r") == Some(r.as_str()))
            .count()
    }

    fn texts(doc: &roxmltree::Document<'_>) -> Vec<String> {
        doc.descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text())
            .map(|t| t.trim().to_owned())
            .collect()
    }

    #[test]
    fn a_log_plot_has_a_point_per_run_a_ring_per_median_and_labelled_ticks() {
        let runs = runs(|s, k, f| 0.05 * 10f64.powi(s as i32) * (1.0 + f as f64) * k as f64);
        let figure = Figure {
            title: "time",
            y_title: "time to plan (s, log scale)",
            scale: Scale::Log,
        };
        let svg = scatter(&runs, &[4, 8], &figure).unwrap();
        let doc = roxmltree::Document::parse(&svg).expect("the SVG is XML");
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        // One point per run, plus one key per UAV count in the legend.
        assert_eq!(circles(&doc, POINT_RADIUS), runs.len() + 2);
        // One ring per (size, UAV count), plus the legend's key for them.
        assert_eq!(circles(&doc, MEDIAN_RADIUS), 3 * 2 + 1);
        // The medians of each UAV count are joined: one line in its colour per UAV count.
        for colour in &COLOURS[..2] {
            let hex = format!("#{:02X}{:02X}{:02X}", colour.0, colour.1, colour.2);
            let joined = doc
                .descendants()
                .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke") == Some(&hex))
                .count();
            assert_eq!(joined, 1, "lines in {hex}");
        }
        let texts = texts(&doc);
        for expected in [
            "1,000",
            "2,000",
            "5,000",
            "10,000",
            "0.2",
            "1",
            "10",
            "100",
            "4 UAVs",
            "8 UAVs",
            "median per field size",
            "free cells (log scale)",
            "time to plan (s, log scale)",
        ] {
            assert!(
                texts.iter().any(|t| t == expected),
                "no text {expected:?} in {texts:?}"
            );
        }
        // Gridlines: more lines than the axes and the legend's border.
        let lines = doc.descendants().filter(|n| n.has_tag_name("line")).count();
        assert!(lines > 20, "{lines} lines");
    }

    #[test]
    fn a_linear_plot_starts_at_zero_and_takes_zero_gaps() {
        let runs = runs(|s, k, f| if f == 0 { 0.0 } else { (s * k + f) as f64 });
        let figure = Figure {
            title: "gap",
            y_title: "epochs above the lower bound (%)",
            scale: Scale::Linear,
        };
        let svg = scatter(&runs, &[4, 8], &figure).unwrap();
        let doc = roxmltree::Document::parse(&svg).expect("the SVG is XML");
        assert_eq!(circles(&doc, POINT_RADIUS), runs.len() + 2);
        assert_eq!(circles(&doc, MEDIAN_RADIUS), 3 * 2 + 1);
        let texts = texts(&doc);
        for expected in ["0", "5", "10", "epochs above the lower bound (%)"] {
            assert!(
                texts.iter().any(|t| t == expected),
                "no text {expected:?} in {texts:?}"
            );
        }
    }

    #[test]
    fn no_runs_or_one_run_still_draw() {
        let figure = Figure {
            title: "time",
            y_title: "s",
            scale: Scale::Log,
        };
        let svg = scatter(&[], &[4], &figure).unwrap();
        roxmltree::Document::parse(&svg).expect("the SVG is XML");
        let one = [Run {
            size: 8,
            n_uavs: 4,
            n_free: 50,
            value: 0.0,
        }];
        let svg = scatter(&one, &[4], &figure).unwrap();
        let doc = roxmltree::Document::parse(&svg).expect("the SVG is XML");
        assert_eq!(circles(&doc, POINT_RADIUS), 2);
    }

    #[test]
    fn labels_group_thousands_and_trim_fractions() {
        assert_eq!(label(12_000.0), "12,000");
        assert_eq!(label(500.0), "500");
        assert_eq!(label(0.05), "0.05");
        assert_eq!(label(0.0), "0");
        assert_eq!(label(2.5), "2.5");
    }
}
