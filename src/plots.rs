//! PNG figures like the paper's (plotters, bitmap backend, embedded font).

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

use bto_core::{GridWorld, PipelineResult, Point, StageName};

static FONT: Once = Once::new();
static FONT_BYTES: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

fn ensure_font() {
    FONT.call_once(|| {
        // The embedded font is valid; a failure would only lose the labels.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES);
    });
}

type PlotResult = Result<(), Box<dyn std::error::Error>>;

/// The paper's colours: start tree blue, goal tree red; raw red,
/// down-sampled yellow, up-sampled green, smoothed blue.
pub fn stage_colour(name: StageName) -> RGBColor {
    match name {
        StageName::Raw => RGBColor(220, 30, 30),
        StageName::Downsampled => RGBColor(230, 190, 0),
        StageName::Upsampled => RGBColor(0, 170, 0),
        StageName::Smoothed => RGBColor(20, 60, 230),
    }
}

/// Draw the map with both trees and every path stage.
pub fn draw_paths(path: &Path, world: &GridWorld, result: &PipelineResult, title: &str) -> PlotResult {
    ensure_font();
    let (w, h) = (world.width() as u32, world.height() as u32);
    let header = 30u32;
    let mut buf = vec![255u8; (w * (h + header) * 3) as usize];
    for y in 0..h {
        for x in 0..w {
            if world.cell_blocked(x as i64, y as i64) {
                let i = (((y + header) * w + x) * 3) as usize;
                buf[i..i + 3].copy_from_slice(&[40, 40, 40]);
            }
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h + header)).into_drawing_area();
        root.draw(&Text::new(title.to_string(), (6, 6), ("sans-serif", 16).into_font()))?;
        let area = root.margin(header, 0, 0, 0);
        draw_search(&area, result, &|p: &Point| (p.x.round() as i32, p.y.round() as i32))?;
        let mut y = 4;
        for s in &result.stages {
            let label = format!("{} {:.1}", s.name.as_str(), s.length);
            root.draw(&Text::new(
                label,
                (w as i32 - 150, y),
                ("sans-serif", 11).into_font().color(&stage_colour(s.name)),
            ))?;
            y += 12;
        }
        root.present()?;
    }
    image_save(path, &buf, w, h + header)
}

/// Both trees (light blue / light red), every stage in the paper's colours,
/// start and goal markers, through `to_px` (world → pixel).
fn draw_search<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    result: &PipelineResult,
    to_px: &dyn Fn(&Point) -> (i32, i32),
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for (tree, colour) in
        [(&result.plan.start_tree, RGBColor(120, 160, 255)), (&result.plan.goal_tree, RGBColor(255, 140, 140))]
    {
        for (a, b) in tree.edges() {
            area.draw(&PathElement::new(vec![to_px(&a), to_px(&b)], colour))?;
        }
    }
    for s in &result.stages {
        let pts: Vec<(i32, i32)> = s.points.iter().map(to_px).collect();
        area.draw(&PathElement::new(pts, stage_colour(s.name).stroke_width(2)))?;
    }
    if let Some(first) = result.stages.first() {
        let (a, b) = (first.points[0], *first.points.last().expect("non-empty path"));
        area.draw(&Circle::new(to_px(&a), 5, RGBColor(0, 0, 255).filled()))?;
        area.draw(&Circle::new(to_px(&b), 5, RGBColor(255, 0, 0).filled()))?;
    }
    Ok(())
}

fn image_save(path: &Path, buf: &[u8], w: u32, h: u32) -> PlotResult {
    let mut root = BitMapBackend::new(path, (w, h));
    for y in 0..h {
        for x in 0..w {
            let i = ((y * w + x) * 3) as usize;
            root.draw_pixel((x as i32, y as i32), RGBColor(buf[i], buf[i + 1], buf[i + 2]).to_backend_color())?;
        }
    }
    root.present()?;
    Ok(())
}

/// One series of a grouped bar chart: planner name and one value per map.
pub struct Series {
    pub name: String,
    pub values: Vec<f64>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(20, 60, 230),
    RGBColor(220, 30, 30),
    RGBColor(0, 150, 0),
    RGBColor(230, 150, 0),
    RGBColor(140, 0, 170),
    RGBColor(0, 160, 170),
];

/// Grouped bars: one group per map, one bar per series.
pub fn grouped_bars(
    path: &Path,
    title: &str,
    y_label: &str,
    maps: &[String],
    series: &[Series],
    log: bool,
) -> PlotResult {
    ensure_font();
    let root = BitMapBackend::new(path, (1000, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let finite = series.iter().flat_map(|s| s.values.iter().copied()).filter(|v| v.is_finite() && *v > 0.0);
    let max = finite.clone().fold(0.0f64, f64::max).max(1e-6) * 1.15;
    let min = finite.fold(f64::INFINITY, f64::min).min(max / 10.0);
    let n = series.len().max(1) as f64;
    let groups = maps.len() as f64;
    let mut builder = ChartBuilder::on(&root);
    builder.caption(title, ("sans-serif", 22)).margin(12).x_label_area_size(40).y_label_area_size(70);
    let x_fmt = |x: &f64| {
        let i = x.floor() as usize;
        if (x - x.floor() - 0.5).abs() < 1e-6 && i < maps.len() { maps[i].clone() } else { String::new() }
    };
    let bar = |chart_x: f64, k: usize| (chart_x + 0.1 + 0.8 * k as f64 / n, chart_x + 0.1 + 0.8 * (k + 1) as f64 / n);
    // The same drawing on a log or a linear axis (different chart types).
    macro_rules! bars {
        ($chart:expr, $base:expr) => {{
            let mut chart = $chart;
            let base = $base;
            chart
                .configure_mesh()
                .x_labels(maps.len() * 2 + 1)
                .x_label_formatter(&x_fmt)
                .y_desc(y_label)
                .disable_x_mesh()
                .draw()?;
            for (k, s) in series.iter().enumerate() {
                let c = PALETTE[k % PALETTE.len()];
                chart
                    .draw_series(s.values.iter().enumerate().filter(|(_, v)| v.is_finite() && **v > base).map(
                        |(i, v)| {
                            let (x0, x1) = bar(i as f64, k);
                            Rectangle::new([(x0, base), (x1, *v)], c.filled())
                        },
                    ))?
                    .label(s.name.clone())
                    .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], c.filled()));
            }
            chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        }};
    }
    if log {
        bars!(builder.build_cartesian_2d(0.0..groups, (min * 0.8..max).log_scale())?, min * 0.8);
    } else {
        bars!(builder.build_cartesian_2d(0.0..groups, 0.0..max)?, 0.0);
    }
    root.present()?;
    Ok(())
}

/// Lines: x values shared, one line per series (e.g. cost vs iterations).
pub fn lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    xs: &[f64],
    series: &[Series],
    log_x: bool,
) -> PlotResult {
    ensure_font();
    let root = BitMapBackend::new(path, (900, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let ys = series.iter().flat_map(|s| s.values.iter().copied()).filter(|v| v.is_finite());
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo.is_finite() { (lo * 0.95, hi * 1.05) } else { (0.0, 1.0) };
    let (x0, x1) =
        (xs.iter().copied().fold(f64::INFINITY, f64::min), xs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    let mut builder = ChartBuilder::on(&root);
    builder.caption(title, ("sans-serif", 22)).margin(12).x_label_area_size(40).y_label_area_size(70);
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw()?;
            for (k, s) in series.iter().enumerate() {
                let c = PALETTE[k % PALETTE.len()];
                let pts: Vec<(f64, f64)> =
                    xs.iter().copied().zip(s.values.iter().copied()).filter(|(_, y)| y.is_finite()).collect();
                chart
                    .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?
                    .label(s.name.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], c.stroke_width(2)));
                chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 3, c.filled())))?;
            }
            chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        }};
    }
    if log_x {
        body!(builder.build_cartesian_2d((x0..x1).log_scale(), lo..hi)?);
    } else {
        body!(builder.build_cartesian_2d(x0..x1, lo..hi)?);
    }
    root.present()?;
    Ok(())
}

/// dy/dx along the up-sampled and the smoothed path (the paper's derivative figure).
pub fn slopes(path: &Path, title: &str, up: &[(f64, f64)], smooth: &[(f64, f64)]) -> PlotResult {
    ensure_font();
    let root = BitMapBackend::new(path, (900, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let clip = |v: f64| v.clamp(-5.0, 5.0);
    let s_max = up.iter().chain(smooth).map(|p| p.0).fold(1.0, f64::max);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..s_max, -5.2..5.2)?;
    chart.configure_mesh().x_desc("arc length (px)").y_desc("dy/dx (clipped to ±5)").draw()?;
    let green = stage_colour(StageName::Upsampled);
    let blue = stage_colour(StageName::Smoothed);
    // Up-sampled: piecewise constant, so draw it as steps.
    let mut steps = Vec::new();
    for w in up.windows(2) {
        steps.push((w[0].0, clip(w[0].1)));
        steps.push(((w[0].0 + w[1].0) / 2.0, clip(w[0].1)));
        steps.push(((w[0].0 + w[1].0) / 2.0, clip(w[1].1)));
    }
    if let Some(l) = up.last() {
        steps.push((l.0, clip(l.1)));
    }
    chart
        .draw_series(LineSeries::new(steps, green.stroke_width(2)))?
        .label("up-sampled")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], green.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(smooth.iter().map(|&(s, v)| (s, clip(v))), blue.stroke_width(2)))?
        .label("smoothed")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], blue.stroke_width(2)));
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}

/// Top view of a cloud (highest point per pixel, coloured by height), with
/// the solid columns outlined, both trees, every path stage and, when
/// given, a mission's waypoints (local frame) joined by its straight legs.
pub fn draw_cloud_top(
    path: &Path,
    cloud: &bto_core::cloud::PointCloud,
    solid: Option<&bto_core::world::ColumnGrid>,
    result: Option<&PipelineResult>,
    waypoints: &[Point],
    title: &str,
) -> PlotResult {
    ensure_font();
    let b = cloud.local_bounds();
    let extent = (b.max[0] - b.min[0]).max(b.max[1] - b.min[1]).max(1e-6);
    let px = (extent / 900.0).max(0.2);
    let w = ((b.max[0] - b.min[0]) / px).ceil() as u32 + 1;
    let h = ((b.max[1] - b.min[1]) / px).ceil() as u32 + 1;
    let header = 30u32;
    let mut top = vec![f32::NAN; (w * h) as usize];
    for p in &cloud.points {
        let x = ((p[0] as f64 - b.min[0]) / px) as u32;
        let y = h - 1 - ((p[1] as f64 - b.min[1]) / px) as u32; // north up
        let t = &mut top[(y * w + x) as usize];
        if t.is_nan() || p[2] > *t {
            *t = p[2];
        }
    }
    let (zmin, zmax) = (b.min[2] as f32, b.max[2].max(b.min[2] + 1e-3) as f32);
    let mut buf = vec![255u8; (w * (h + header) * 3) as usize];
    for y in 0..h {
        for x in 0..w {
            let t = top[(y * w + x) as usize];
            if t.is_nan() {
                continue;
            }
            let u = ((t - zmin) / (zmax - zmin)).clamp(0.0, 1.0) as f64;
            let c = plotters::style::colors::colormaps::ViridisRGB::get_color(u);
            let i = (((y + header) * w + x) * 3) as usize;
            buf[i..i + 3].copy_from_slice(&[c.0, c.1, c.2]);
        }
    }
    if let Some(g) = solid {
        // Darken solid cells.
        for y in 0..h {
            for x in 0..w {
                let wx = b.min[0] + (x as f64 + 0.5) * px;
                let wy = b.min[1] + ((h - 1 - y) as f64 + 0.5) * px;
                let cx = ((wx - g.origin[0]) / g.cell).floor();
                let cy = ((wy - g.origin[1]) / g.cell).floor();
                if cx >= 0.0
                    && cy >= 0.0
                    && (cx as usize) < g.nx
                    && (cy as usize) < g.ny
                    && g.solid[cy as usize * g.nx + cx as usize]
                {
                    let i = (((y + header) * w + x) * 3) as usize;
                    // Blend towards dark red: solid building columns.
                    let tint = [120u16, 20, 20];
                    for k in 0..3 {
                        buf[i + k] = ((buf[i + k] as u16 + tint[k]) / 2) as u8;
                    }
                }
            }
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h + header)).into_drawing_area();
        root.draw(&Text::new(title.to_string(), (6, 6), ("sans-serif", 16).into_font()))?;
        let area = root.margin(header, 0, 0, 0);
        let to_px = |p: &Point| (((p.x - b.min[0]) / px) as i32, (h as i32 - 1) - ((p.y - b.min[1]) / px) as i32);
        if let Some(r) = result {
            draw_search(&area, r, &to_px)?;
        }
        if !waypoints.is_empty() {
            let legs: Vec<(i32, i32)> = waypoints.iter().map(&to_px).collect();
            area.draw(&PathElement::new(legs.clone(), WHITE.stroke_width(2)))?;
            for c in legs {
                area.draw(&Circle::new(c, 4, WHITE.filled()))?;
                area.draw(&Circle::new(c, 4, BLACK.stroke_width(1)))?;
            }
        }
        root.present()?;
    }
    image_save(path, &buf, w, h + header)
}

/// The colour of each kind of ground cell, in the ground plot and the
/// app's overlay: blocked ones by reason, free ones by component.
pub mod ground_colours {
    use bto_core::world::GroundGrid;
    use bto_core::world::ground::Blocked;

    pub fn blocked(b: Blocked) -> [u8; 3] {
        match b {
            Blocked::Building => [128, 128, 128],
            Blocked::Obstacle => [200, 50, 50],
            Blocked::Water => [50, 90, 210],
            Blocked::NoGround => [25, 25, 25],
            Blocked::Step => [240, 200, 0],
            Blocked::Steep => [240, 120, 30],
            Blocked::Rough => [150, 70, 190],
        }
    }

    /// Free, but too close to blocked cells for the rover's width.
    pub const TOO_NARROW: [u8; 3] = [235, 185, 185];
    /// The component the start lies in (or the largest).
    pub const MAIN: [u8; 3] = [80, 190, 80];
    /// Other components, in turn.
    pub const OTHERS: [[u8; 3]; 4] = [[150, 215, 190], [190, 210, 120], [210, 190, 140], [170, 200, 150]];

    /// The short name of a reason, for legends.
    pub fn name(b: Blocked) -> &'static str {
        match b {
            Blocked::Building => "building",
            Blocked::Obstacle => "obstacle",
            Blocked::Water => "water",
            Blocked::NoGround => "no ground",
            Blocked::Step => "step (kerb)",
            Blocked::Steep => "too steep",
            Blocked::Rough => "too rough",
        }
    }

    /// The largest drivable component (0 if none).
    pub fn largest_component(g: &GroundGrid) -> u32 {
        let mut sizes = vec![0usize; g.stats.components + 1];
        for c in 0..g.nx * g.ny {
            sizes[g.cell_component(c) as usize] += 1;
        }
        (1..sizes.len()).max_by_key(|&k| sizes[k]).unwrap_or(0) as u32
    }

    /// The component drawn as the main one: the start's, or the largest.
    pub fn main_component(g: &GroundGrid, start: Option<&bto_core::Point>) -> u32 {
        start.and_then(|s| g.component_at(s)).unwrap_or_else(|| largest_component(g))
    }

    /// Cell `c`'s colour, `main` the component drawn as the main one.
    pub fn cell(g: &GroundGrid, c: usize, main: u32) -> [u8; 3] {
        match (g.cell_reason(c), g.cell_component(c)) {
            (Some(b), _) => blocked(b),
            (None, 0) => TOO_NARROW,
            (None, k) if k == main => MAIN,
            (None, k) => OTHERS[k as usize % OTHERS.len()],
        }
    }
}

/// The rover's drivable-ground grid from above, coloured by the reason each
/// cell is blocked and by drivable component (the start's, or the largest,
/// green), with a legend of the blocked cells' counts and, when given, the
/// plan's trees and stages (local frame).
pub fn draw_ground(
    path: &Path,
    g: &bto_core::world::GroundGrid,
    result: Option<&PipelineResult>,
    start: Option<&Point>,
    title: &str,
) -> PlotResult {
    ensure_font();
    // About 900 pixels across: whole cells per pixel or pixels per cell.
    let longest = g.nx.max(g.ny) as f64;
    let scale = 900.0 / longest;
    let (w, h) = (((g.nx as f64) * scale).ceil() as u32, ((g.ny as f64) * scale).ceil() as u32);
    let header = 52u32;
    let main = ground_colours::main_component(g, start);
    let mut buf = vec![255u8; (w * (h + header) * 3) as usize];
    for y in 0..h {
        for x in 0..w {
            let cx = ((x as f64 + 0.5) / scale) as usize;
            let cy = (((h - 1 - y) as f64 + 0.5) / scale) as usize;
            let c = cy.min(g.ny - 1) * g.nx + cx.min(g.nx - 1);
            let i = (((y + header) * w + x) * 3) as usize;
            buf[i..i + 3].copy_from_slice(&ground_colours::cell(g, c, main));
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h + header)).into_drawing_area();
        root.draw(&Text::new(title.to_string(), (6, 4), ("sans-serif", 15).into_font()))?;
        let s = &g.stats;
        let counts = s.by_reason();
        let mut items: Vec<([u8; 3], String)> = vec![
            (ground_colours::MAIN, format!("drivable ({:.0} %)", 100.0 * g.drivable_fraction())),
            (ground_colours::OTHERS[1], format!("other components ({})", s.components.saturating_sub(1))),
            (ground_colours::TOO_NARROW, "too narrow".into()),
        ];
        items.extend(
            counts
                .iter()
                .filter(|(_, n)| *n > 0)
                .map(|(b, n)| (ground_colours::blocked(*b), format!("{} {n}", ground_colours::name(*b)))),
        );
        let (mut x, mut y) = (6i32, 24i32);
        for (colour, label) in items {
            let width = 18 + 7 * label.len() as i32;
            if x + width > w as i32 {
                (x, y) = (6, y + 14);
            }
            let [r, gr, b] = colour;
            root.draw(&Rectangle::new([(x, y + 2), (x + 10, y + 12)], RGBColor(r, gr, b).filled()))?;
            root.draw(&Rectangle::new([(x, y + 2), (x + 10, y + 12)], BLACK))?;
            root.draw(&Text::new(label, (x + 14, y), ("sans-serif", 12).into_font()))?;
            x += width;
        }
        let area = root.margin(header, 0, 0, 0);
        let to_px = |p: &Point| {
            let (fx, fy) = ((p.x - g.origin[0]) / g.cell * scale, (p.y - g.origin[1]) / g.cell * scale);
            (fx as i32, h as i32 - 1 - fy as i32)
        };
        if let Some(r) = result {
            draw_search(&area, r, &to_px)?;
        } else if let Some(s) = start {
            area.draw(&Circle::new(to_px(s), 5, RGBColor(0, 0, 255).filled()))?;
        }
        root.present()?;
    }
    image_save(path, &buf, w, h + header)
}

/// A campaign's figure: the success rate against the swept value with its
/// 95 % Wilson intervals as error bars (when there is a sweep), and a
/// histogram of the runs' minimum clearance.
pub fn campaign_plot(
    path: &Path,
    title: &str,
    c: &crate::report::campaign::CampaignReport,
    clearances: &[f64],
) -> PlotResult {
    ensure_font();
    let root = BitMapBackend::new(path, (1000, 460)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    let (left, right) = root.split_horizontally(560);
    if !c.sweep.is_empty() {
        let xs: Vec<f64> = c.sweep.iter().map(|p| p.value).collect();
        let (x0, x1) =
            (xs.iter().copied().fold(f64::INFINITY, f64::min), xs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        let pad = ((x1 - x0) * 0.08).max(0.5);
        let mut chart = ChartBuilder::on(&left)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((x0 - pad)..(x1 + pad), 0.0..1.05)?;
        let x_desc = c.sweep_param.clone().unwrap_or_default();
        chart.configure_mesh().x_desc(x_desc).y_desc("success rate (95 % Wilson interval)").draw()?;
        let blue = PALETTE[0];
        // Error bars: the interval, with caps.
        let cap = pad * 0.3;
        for p in &c.sweep {
            let (x, lo, hi) = (p.value, p.wilson_low, p.wilson_high);
            for seg in [[(x, lo), (x, hi)], [(x - cap, lo), (x + cap, lo)], [(x - cap, hi), (x + cap, hi)]] {
                chart.draw_series(std::iter::once(PathElement::new(seg.to_vec(), blue.stroke_width(1))))?;
            }
        }
        chart.draw_series(LineSeries::new(c.sweep.iter().map(|p| (p.value, p.success_rate)), blue.stroke_width(2)))?;
        chart.draw_series(c.sweep.iter().map(|p| Circle::new((p.value, p.success_rate), 4, blue.filled())))?;
        if let Some(m) = c.min_success_rate {
            let red = PALETTE[1];
            chart.draw_series(LineSeries::new([(x0 - pad, m), (x1 + pad, m)], red.stroke_width(1)))?;
        }
    } else {
        left.draw(&Text::new(
            format!(
                "{}/{} runs passed: {:.0} % [{:.0} %, {:.0} %]",
                c.passed,
                c.runs,
                100.0 * c.success_rate,
                100.0 * c.wilson_low,
                100.0 * c.wilson_high
            ),
            (20, 60),
            ("sans-serif", 18).into_font(),
        ))?;
    }
    let v: Vec<f64> = clearances.iter().copied().filter(|x| x.is_finite()).collect();
    if !v.is_empty() {
        let (lo, hi) =
            (v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        let bins = 20usize;
        let width = ((hi - lo) / bins as f64).max(1e-3);
        let mut counts = vec![0u32; bins];
        for x in &v {
            counts[(((x - lo) / width) as usize).min(bins - 1)] += 1;
        }
        let top = *counts.iter().max().unwrap_or(&1);
        let mut chart = ChartBuilder::on(&right)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(lo..(lo + width * bins as f64), 0u32..top + 1)?;
        chart.configure_mesh().x_desc("minimum clearance, m").y_desc("runs").draw()?;
        chart.draw_series(counts.iter().enumerate().map(|(k, n)| {
            let x = lo + k as f64 * width;
            Rectangle::new([(x, 0), (x + width, *n)], PALETTE[2].mix(0.7).filled())
        }))?;
    }
    root.present()?;
    Ok(())
}
