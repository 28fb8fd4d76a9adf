//! Figures as plain data, rendered to SVG, PNG and CSV.
//!
//! A [`Figure`] is one or more [`Panel`]s side by side under a common title.
//! A panel is either an x–y plot of [`Series`] (lines, markers or both, with
//! optional logarithmic axes) or a [`CategoryGrid`]: a rectangular grid of
//! cells coloured by category, as for a basin-of-attraction map. The renderer
//! does no numerics; it only draws what it is given.
//!
//! Text is drawn with DejaVu Sans, embedded in the binary and registered with
//! plotters at first use, so PNGs render the paper's symbols (μ̄, λ₁, θ′, τ,
//! E₂, K_i) on a machine without any system fonts.
//!
//! Non-finite points (NaN, ±∞) are never drawn and never written to CSV; in a
//! line they break the line, so a data layer can insert a NaN to avoid joining
//! across an angle wrap. On a logarithmic axis non-positive values are skipped
//! as well.
//!
//! ```no_run
//! use hybridsim::output::plot::{Figure, Panel, Series, write_all};
//! let pts: Vec<(f64, f64)> = (0..100).map(|k| (k as f64, (k as f64 / 10.0).sin())).collect();
//! let fig = Figure::single(
//!     "fig06",
//!     "Largest Lyapunov exponent",
//!     Panel::xy("μ̄", "λ₁", vec![Series::line("reference", pts)]),
//! );
//! let files = write_all(&fig, std::path::Path::new("out")).unwrap();
//! println!("{}", files.png.display());
//! ```

use crate::error::{Error, Result};
use crate::output::write_atomically;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::element::{DashedPathElement, PathElement};
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Size in pixels of a one-panel figure when [`Figure::size`] is `None`.
pub const DEFAULT_SIZE: (u32, u32) = (1200, 800);

/// Width in pixels given to each panel of a multi-panel figure by default.
const PANEL_WIDTH: u32 = 800;

/// The Okabe–Ito colour-blind-safe palette, ordered so that the first colours
/// contrast most with each other and with white; yellow, weak on white, last.
pub const PALETTE: [(u8, u8, u8); 8] = [
    (0, 114, 178),   // blue
    (213, 94, 0),    // vermillion
    (0, 158, 115),   // bluish green
    (230, 159, 0),   // orange
    (204, 121, 167), // reddish purple
    (86, 180, 233),  // sky blue
    (0, 0, 0),       // black
    (240, 228, 66),  // yellow
];

/// Font sizes in pixels, chosen for legibility at 1200 × 800 (all ≥ 16 px).
const TITLE_PX: u32 = 32;
const PANEL_TITLE_PX: u32 = 26;
const AXIS_LABEL_PX: u32 = 24;
const TICK_PX: u32 = 19;
const LEGEND_PX: u32 = 20;

/// Line width in pixels of line series.
const LINE_WIDTH: u32 = 2;

/// Fill of grid cells that have no category (not computed).
const MISSING_CELL: RGBColor = RGBColor(225, 225, 225);

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Style {
    /// A solid line through the points in order.
    Line,
    /// A dashed line through the points in order.
    Dashed,
    /// Filled circular markers of the given radius in pixels.
    Points(u32),
    /// A solid line with markers of the given radius in pixels.
    LinePoints(u32),
}

/// One data series of an x–y panel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// Legend text; an empty label keeps the series out of the legend.
    pub label: String,
    /// The data, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// How to draw it.
    pub style: Style,
    /// Index into [`PALETTE`] (taken modulo its length).
    pub colour: usize,
}

impl Series {
    /// A solid-line series in palette colour 0.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            style: Style::Line,
            colour: 0,
        }
    }

    /// A marker series (radius `size` px) in palette colour 0.
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>, size: u32) -> Self {
        Series {
            label: label.into(),
            points,
            style: Style::Points(size),
            colour: 0,
        }
    }

    /// The same series in palette colour `colour`.
    #[must_use]
    pub fn with_colour(mut self, colour: usize) -> Self {
        self.colour = colour;
        self
    }

    /// The same series drawn with `style`.
    #[must_use]
    pub fn with_style(mut self, style: Style) -> Self {
        self.style = style;
        self
    }
}

/// A rectangular grid of cells, each with a category or none (e.g. a basin
/// map: initial conditions coloured by the attractor they reach).
///
/// Cell `(i, j)` (column `i` along x, row `j` along y, both from the lower
/// left) is `cells[j * nx + i]` and covers
/// `[x0 + i·Δx, x0 + (i+1)·Δx] × [y0 + j·Δy, y0 + (j+1)·Δy]`.
/// Category `k` is drawn in palette colour `k`; `None` cells in light grey.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CategoryGrid {
    /// `(x0, x1)`: the x extent of the whole grid.
    pub x_extent: (f64, f64),
    /// `(y0, y1)`: the y extent of the whole grid.
    pub y_extent: (f64, f64),
    /// Number of columns.
    pub nx: usize,
    /// Number of rows.
    pub ny: usize,
    /// Row-major category indices, `nx · ny` of them.
    pub cells: Vec<Option<usize>>,
    /// Category names, shown in the legend.
    pub categories: Vec<String>,
}

impl CategoryGrid {
    /// Centre of cell `(i, j)`.
    pub fn cell_centre(&self, i: usize, j: usize) -> (f64, f64) {
        let (dx, dy) = self.cell_size();
        (
            self.x_extent.0 + (i as f64 + 0.5) * dx,
            self.y_extent.0 + (j as f64 + 0.5) * dy,
        )
    }

    fn cell_size(&self) -> (f64, f64) {
        (
            (self.x_extent.1 - self.x_extent.0) / self.nx.max(1) as f64,
            (self.y_extent.1 - self.y_extent.0) / self.ny.max(1) as f64,
        )
    }

    fn validate(&self) -> std::result::Result<(), String> {
        if self.cells.len() != self.nx * self.ny {
            return Err(format!(
                "category grid has {} cells, expected nx·ny = {}·{} = {}",
                self.cells.len(),
                self.nx,
                self.ny,
                self.nx * self.ny
            ));
        }
        for (name, (a, b)) in [("x", self.x_extent), ("y", self.y_extent)] {
            if !(a.is_finite() && b.is_finite() && b > a) {
                return Err(format!(
                    "category grid {name} extent ({a}, {b}) is not finite and increasing"
                ));
            }
        }
        if let Some(k) = self
            .cells
            .iter()
            .flatten()
            .find(|&&k| k >= self.categories.len())
        {
            return Err(format!(
                "category grid cell has category {k}, but only {} categories are named",
                self.categories.len()
            ));
        }
        Ok(())
    }
}

/// What a panel shows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum PanelKind {
    /// Data series on x–y axes.
    Xy(Vec<Series>),
    /// A categorical grid (basin map).
    Grid(CategoryGrid),
}

/// Where the legend goes inside the plotting area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Legend {
    /// No legend.
    None,
    /// Upper left corner.
    UpperLeft,
    /// Upper right corner.
    #[default]
    UpperRight,
    /// Lower left corner.
    LowerLeft,
    /// Lower right corner.
    LowerRight,
}

/// One set of axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Panel {
    /// Title above the axes (may be empty).
    pub title: String,
    /// x-axis label, with the paper's symbols (e.g. `μ̄`, `θ`).
    pub x_label: String,
    /// y-axis label (e.g. `λ₁`, `θ′`).
    pub y_label: String,
    /// What is drawn.
    pub kind: PanelKind,
    /// Fixed x range; `None` fits the data with a small margin.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data with a small margin.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic x axis (x–y panels only).
    pub log_x: bool,
    /// Logarithmic y axis (x–y panels only).
    pub log_y: bool,
    /// Legend placement.
    pub legend: Legend,
}

impl Panel {
    /// An x–y panel with automatic linear axes and the legend upper right.
    pub fn xy(x_label: impl Into<String>, y_label: impl Into<String>, series: Vec<Series>) -> Self {
        Panel {
            title: String::new(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            kind: PanelKind::Xy(series),
            x_range: None,
            y_range: None,
            log_x: false,
            log_y: false,
            legend: Legend::UpperRight,
        }
    }

    /// A categorical-grid panel spanning the grid's extent.
    pub fn grid(
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        grid: CategoryGrid,
    ) -> Self {
        Panel {
            kind: PanelKind::Grid(grid),
            ..Panel::xy(x_label, y_label, Vec::new())
        }
    }

    /// The same panel with a title.
    #[must_use]
    pub fn with_title(mut self, title: impl Into<String>) -> Self {
        self.title = title.into();
        self
    }

    /// The same panel with a fixed x range.
    #[must_use]
    pub fn with_x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// The same panel with a fixed y range.
    #[must_use]
    pub fn with_y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// The same panel with a logarithmic x axis.
    #[must_use]
    pub fn with_log_x(mut self) -> Self {
        self.log_x = true;
        self
    }

    /// The same panel with a logarithmic y axis.
    #[must_use]
    pub fn with_log_y(mut self) -> Self {
        self.log_y = true;
        self
    }

    /// The same panel with the legend at `legend`.
    #[must_use]
    pub fn with_legend(mut self, legend: Legend) -> Self {
        self.legend = legend;
        self
    }
}

/// A figure: panels side by side under one title.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    /// File stem and report anchor, e.g. `fig06`; letters, digits, `-`, `_`, `.`.
    pub id: String,
    /// Title across the top (may be empty).
    pub title: String,
    /// The panels, left to right.
    pub panels: Vec<Panel>,
    /// Size in pixels; `None` gives [`DEFAULT_SIZE`] for one panel and
    /// 800 px of width per panel for more.
    pub size: Option<(u32, u32)>,
}

impl Figure {
    /// A figure of several panels side by side.
    pub fn new(id: impl Into<String>, title: impl Into<String>, panels: Vec<Panel>) -> Self {
        Figure {
            id: id.into(),
            title: title.into(),
            panels,
            size: None,
        }
    }

    /// A one-panel figure.
    pub fn single(id: impl Into<String>, title: impl Into<String>, panel: Panel) -> Self {
        Figure::new(id, title, vec![panel])
    }

    /// The size the figure is rendered at.
    pub fn pixel_size(&self) -> (u32, u32) {
        self.size.unwrap_or_else(|| {
            let n = self.panels.len() as u32;
            if n <= 1 {
                DEFAULT_SIZE
            } else {
                (PANEL_WIDTH * n, DEFAULT_SIZE.1)
            }
        })
    }

    fn validate(&self) -> std::result::Result<(), String> {
        if self.id.is_empty()
            || !self
                .id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
            || self.id.starts_with('.')
        {
            return Err(format!(
                "figure id {:?} is not a plain file stem (letters, digits, '-', '_', '.')",
                self.id
            ));
        }
        if self.panels.is_empty() {
            return Err(format!("figure {} has no panels", self.id));
        }
        let (w, h) = self.pixel_size();
        if w < 200 || h < 150 || w > 20_000 || h > 20_000 {
            return Err(format!("figure size {w} × {h} px is out of range"));
        }
        for p in &self.panels {
            for (name, r) in [("x", p.x_range), ("y", p.y_range)] {
                if let Some((a, b)) = r {
                    if !(a.is_finite() && b.is_finite() && b > a) {
                        return Err(format!(
                            "{name} range ({a}, {b}) is not finite and increasing"
                        ));
                    }
                }
            }
            if let PanelKind::Grid(g) = &p.kind {
                g.validate()?;
            }
        }
        Ok(())
    }
}

/// Paths of the files [`write_all`] wrote.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FigureFiles {
    /// The data, see [`csv_string`].
    pub csv: PathBuf,
    /// The vector image.
    pub svg: PathBuf,
    /// The raster image.
    pub png: PathBuf,
}

/// Write `DIR/<id>.csv`, `DIR/<id>.svg` and `DIR/<id>.png`.
///
/// # Errors
/// [`Error::Output`] if the figure is invalid (see [`render_svg`]) or a file
/// cannot be written.
pub fn write_all(fig: &Figure, dir: &Path) -> Result<FigureFiles> {
    let files = FigureFiles {
        csv: dir.join(format!("{}.csv", fig.id)),
        svg: dir.join(format!("{}.svg", fig.id)),
        png: dir.join(format!("{}.png", fig.id)),
    };
    write_csv(fig, &files.csv)?;
    render_svg(fig, &files.svg)?;
    render_png(fig, &files.png)?;
    Ok(files)
}

/// Render the figure as SVG and write it atomically to `path`.
///
/// # Errors
/// [`Error::Output`] if the figure is invalid (bad id, no panels, a range
/// that is not finite and increasing, a malformed grid), drawing fails or the
/// file cannot be written.
pub fn render_svg(fig: &Figure, path: &Path) -> Result<()> {
    let svg = svg_string(fig).map_err(|e| with_path(e, path))?;
    write_file(path, svg.as_bytes())
}

/// Render the figure as PNG and write it atomically to `path`.
///
/// # Errors
/// As [`render_svg`].
pub fn render_png(fig: &Figure, path: &Path) -> Result<()> {
    let png = png_bytes(fig).map_err(|e| with_path(e, path))?;
    write_file(path, &png)
}

/// Write the figure's data as CSV, atomically, to `path`.
///
/// # Errors
/// [`Error::Output`] if the figure is invalid or the file cannot be written.
pub fn write_csv(fig: &Figure, path: &Path) -> Result<()> {
    fig.validate().map_err(|reason| Error::Output {
        path: path.to_path_buf(),
        reason,
    })?;
    write_file(path, csv_string(fig).as_bytes())
}

/// The figure rendered as an SVG document.
///
/// # Errors
/// [`Error::Output`] (with path `<id>.svg`) if the figure is invalid or drawing fails.
pub fn svg_string(fig: &Figure) -> Result<String> {
    let path = PathBuf::from(format!("{}.svg", fig.id));
    let fail = |reason: String| Error::Output {
        path: path.clone(),
        reason,
    };
    fig.validate().map_err(fail)?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, fig.pixel_size()).into_drawing_area();
        draw_figure(&root, fig).map_err(fail)?;
    }
    Ok(out)
}

/// The figure rendered as PNG file bytes (8-bit RGB).
///
/// # Errors
/// [`Error::Output`] (with path `<id>.png`) if the figure is invalid, drawing
/// or encoding fails.
pub fn png_bytes(fig: &Figure) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let path = PathBuf::from(format!("{}.png", fig.id));
    let fail = |reason: String| Error::Output {
        path: path.clone(),
        reason,
    };
    fig.validate().map_err(fail)?;
    let fig = &raster_text_figure(fig);
    let (w, h) = fig.pixel_size();
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw_figure(&root, fig).map_err(fail)?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&rgb, w, h, image::ColorType::Rgb8)
        .map_err(|e| fail(format!("PNG encoding failed: {e}")))?;
    Ok(png)
}

/// A copy of the figure with every text prepared by [`raster_text`].
fn raster_text_figure(fig: &Figure) -> Figure {
    let mut fig = fig.clone();
    fig.title = raster_text(&fig.title);
    for p in &mut fig.panels {
        for t in [&mut p.title, &mut p.x_label, &mut p.y_label] {
            *t = raster_text(t);
        }
        match &mut p.kind {
            PanelKind::Xy(series) => {
                for s in series {
                    s.label = raster_text(&s.label);
                }
            }
            PanelKind::Grid(g) => {
                for c in &mut g.categories {
                    *c = raster_text(c);
                }
            }
        }
    }
    fig
}

/// Move each combining mark (U+0300–U+036F, e.g. the macron of μ̄) in front of
/// its base character. plotters' glyph rasteriser ignores side bearings and
/// places every glyph at the pen position, so a zero-advance mark drawn
/// *before* its base lands over it, whereas in the normal order it lands to
/// the right. SVG keeps the normal order: viewers shape text properly.
fn raster_text(s: &str) -> String {
    let is_mark = |c: char| ('\u{300}'..='\u{36f}').contains(&c);
    let mut out: Vec<char> = Vec::with_capacity(s.len());
    let mut base_at = None;
    for c in s.chars() {
        match (is_mark(c), base_at) {
            (true, Some(i)) => out.insert(i, c),
            _ => {
                base_at = Some(out.len());
                out.push(c);
            }
        }
    }
    out.into_iter().collect()
}

/// The figure's data as CSV in long format: header `panel,series,x,y`, then
/// one row per finite point. `panel` is the panel's title, or its 1-based
/// position when untitled; `series` is the series label (or `series<k>`,
/// 1-based, when unlabelled). For a grid panel each category is a series and
/// its rows are the centres of its cells. Numbers use Rust's shortest
/// round-trip formatting; text fields are quoted when they need it.
pub fn csv_string(fig: &Figure) -> String {
    let mut out = String::from("panel,series,x,y\n");
    for (p_idx, panel) in fig.panels.iter().enumerate() {
        let panel_name = if panel.title.is_empty() {
            (p_idx + 1).to_string()
        } else {
            panel.title.clone()
        };
        let panel_field = csv_field(&panel_name);
        let mut row = |series: &str, x: f64, y: f64| {
            if x.is_finite() && y.is_finite() {
                // Writing to a String cannot fail.
                let _ = writeln!(out, "{panel_field},{series},{x},{y}");
            }
        };
        match &panel.kind {
            PanelKind::Xy(series) => {
                for (s_idx, s) in series.iter().enumerate() {
                    let name = if s.label.is_empty() {
                        format!("series{}", s_idx + 1)
                    } else {
                        s.label.clone()
                    };
                    let name = csv_field(&name);
                    for &(x, y) in &s.points {
                        row(&name, x, y);
                    }
                }
            }
            PanelKind::Grid(g) => {
                for (k, cat) in g.categories.iter().enumerate() {
                    let name = csv_field(cat);
                    for j in 0..g.ny {
                        for i in 0..g.nx {
                            if g.cells.get(j * g.nx + i) == Some(&Some(k)) {
                                let (x, y) = g.cell_centre(i, j);
                                row(&name, x, y);
                            }
                        }
                    }
                }
            }
        }
    }
    out
}

/// Quote a CSV text field if it contains a separator, quote or line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn with_path(e: Error, path: &Path) -> Error {
    match e {
        Error::Output { reason, .. } => Error::Output {
            path: path.to_path_buf(),
            reason,
        },
        other => other,
    }
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomically(path, bytes).map_err(|e| Error::Output {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// Register the embedded DejaVu Sans as plotters' `sans-serif` family, once.
/// plotters' `ab_glyph` font backend knows only registered fonts, which is
/// what makes rendering independent of the system's fonts.
fn ensure_fonts() -> std::result::Result<(), String> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let fonts = [
                (FontStyle::Normal, dejavu::sans::regular()),
                (FontStyle::Bold, dejavu::sans::bold()),
                (FontStyle::Italic, dejavu::sans::oblique()),
                (FontStyle::Oblique, dejavu::sans::oblique()),
            ];
            for (style, bytes) in fonts {
                plotters::style::register_font("sans-serif", style, bytes)
                    .map_err(|_| "the embedded DejaVu Sans font failed to load".to_string())?;
            }
            Ok(())
        })
        .clone()
}

fn colour(index: usize) -> RGBColor {
    let (r, g, b) = PALETTE[index % PALETTE.len()];
    RGBColor(r, g, b)
}

fn font(px: u32) -> TextStyle<'static> {
    ("sans-serif", px).into_font().color(&BLACK)
}

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
) -> std::result::Result<(), String> {
    ensure_fonts()?;
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing failed: {e}");
    root.fill(&WHITE).map_err(err)?;
    let body = if fig.title.is_empty() {
        root.clone()
    } else {
        // The top margin keeps the title's ascenders clear of the edge.
        root.margin(12, 0, 0, 0)
            .titled(&fig.title, font(TITLE_PX))
            .map_err(err)?
    };
    let areas = body.split_evenly((1, fig.panels.len()));
    for (panel, area) in fig.panels.iter().zip(&areas) {
        draw_panel(area, panel)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> std::result::Result<(), String> {
    match &panel.kind {
        PanelKind::Xy(series) => {
            let x = panel
                .x_range
                .unwrap_or_else(|| auto_range(series, |p| p.0, panel.log_x));
            let y = panel
                .y_range
                .unwrap_or_else(|| auto_range(series, |p| p.1, panel.log_y));
            let x = sanitise_log_range(x, panel.log_x);
            let y = sanitise_log_range(y, panel.log_y);
            let (xr, yr) = (x.0..x.1, y.0..y.1);
            match (panel.log_x, panel.log_y) {
                (false, false) => draw_xy(area, panel, series, xr, yr, x, y),
                (true, false) => draw_xy(area, panel, series, xr.log_scale(), yr, x, y),
                (false, true) => draw_xy(area, panel, series, xr, yr.log_scale(), x, y),
                (true, true) => draw_xy(area, panel, series, xr.log_scale(), yr.log_scale(), x, y),
            }
        }
        PanelKind::Grid(grid) => draw_grid(area, panel, grid),
    }
}

/// Data range along one axis over all finite (and, on a log axis, positive)
/// values, widened by 5 % of its span (a factor on a log axis); a degenerate
/// or empty range is widened to something drawable.
fn auto_range(series: &[Series], coord: impl Fn(&(f64, f64)) -> f64, log: bool) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in series {
        for p in &s.points {
            let v = coord(p);
            if point_ok(p, false, false) && (!log || v > 0.0) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !(lo <= hi) {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        let (a, b) = (lo.log10(), hi.log10());
        let pad = if b > a { 0.05 * (b - a) } else { 0.5 };
        (10f64.powf(a - pad), 10f64.powf(b + pad))
    } else if hi > lo {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        let pad = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - pad, hi + pad)
    }
}

/// A log axis needs a positive range; fall back to a decade above the upper end.
fn sanitise_log_range((lo, hi): (f64, f64), log: bool) -> (f64, f64) {
    if !log || lo > 0.0 {
        (lo, hi)
    } else if hi > 0.0 {
        (hi * 1e-3, hi)
    } else {
        (1.0, 10.0)
    }
}

fn point_ok(&(x, y): &(f64, f64), log_x: bool, log_y: bool) -> bool {
    x.is_finite() && y.is_finite() && (!log_x || x > 0.0) && (!log_y || y > 0.0)
}

fn in_range(&(x, y): &(f64, f64), xr: (f64, f64), yr: (f64, f64)) -> bool {
    x >= xr.0 && x <= xr.1 && y >= yr.0 && y <= yr.1
}

/// Tick label: plain decimals for moderate magnitudes, scientific otherwise,
/// without trailing zeros.
/// Tick label of `v` on an axis spanning `span`: values within `1e-9 · span`
/// of zero are zero (ticks are computed as `lo + k·step`, so a tick meant to be
/// 0 can come out as ±1e-17).
fn tick_label_on(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span.abs() {
        return "0".into();
    }
    tick_label(v)
}

fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    // Round to 6 significant digits to hide binary noise such as 0.30000000000000004.
    let digits = (5 - a.log10().floor() as i32).clamp(0, 9) as usize;
    let s = format!("{v:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    // Replace the ASCII hyphen with a true minus sign for typographic quality.
    s.replacen('-', "\u{2212}", 1)
}

fn legend_position(l: Legend) -> Option<SeriesLabelPosition> {
    match l {
        Legend::None => None,
        Legend::UpperLeft => Some(SeriesLabelPosition::UpperLeft),
        Legend::UpperRight => Some(SeriesLabelPosition::UpperRight),
        Legend::LowerLeft => Some(SeriesLabelPosition::LowerLeft),
        Legend::LowerRight => Some(SeriesLabelPosition::LowerRight),
    }
}

/// Build the chart frame (title, label areas, mesh) common to both panel kinds.
fn chart_builder<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    panel: &Panel,
) -> ChartBuilder<'a, 'b, DB> {
    let mut b = ChartBuilder::on(area);
    b.margin(18)
        .margin_right(30)
        .x_label_area_size(75)
        .y_label_area_size(105);
    if !panel.title.is_empty() {
        b.caption(&panel.title, font(PANEL_TITLE_PX));
    }
    b
}

fn draw_xy<DB, X, Y>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    series: &[Series],
    x_coord: X,
    y_coord: Y,
    xr: (f64, f64),
    yr: (f64, f64),
) -> std::result::Result<(), String>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing failed: {e}");
    let mut chart = chart_builder(area, panel)
        .build_cartesian_2d(x_coord, y_coord)
        .map_err(err)?;
    let (x_span, y_span) = (xr.1 - xr.0, yr.1 - yr.0);
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .axis_desc_style(font(AXIS_LABEL_PX))
        .label_style(font(TICK_PX))
        .x_label_formatter(&|v| tick_label_on(*v, x_span))
        .y_label_formatter(&|v| tick_label_on(*v, y_span))
        .x_labels(8)
        .y_labels(8)
        .light_line_style(RGBColor(244, 244, 244))
        .bold_line_style(RGBColor(215, 215, 215))
        .axis_style(BLACK.mix(0.8))
        .draw()
        .map_err(err)?;

    let (lx, ly) = (panel.log_x, panel.log_y);
    let mut labelled = false;
    for s in series {
        let c = colour(s.colour);
        let line_style = c.stroke_width(LINE_WIDTH);
        // Runs of drawable points: a NaN (or a non-positive value on a log
        // axis) ends a run, so lines are never drawn through missing data.
        let runs: Vec<Vec<(f64, f64)>> = s
            .points
            .split(|p| !point_ok(p, lx, ly))
            .filter(|r| !r.is_empty())
            .map(<[_]>::to_vec)
            .collect();
        let markers: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| point_ok(p, lx, ly) && in_range(p, xr, yr))
            .collect();
        // Markers first (unlabelled unless they are the whole series), then
        // lines, so that at most one annotation borrows the chart at a time.
        if let Style::LinePoints(size) = s.style {
            chart
                .draw_series(markers.iter().map(|&p| Circle::new(p, size, c.filled())))
                .map_err(err)?;
        }
        let label = if runs.is_empty() {
            format!("{} (no data)", s.label)
        } else {
            s.label.clone()
        };
        labelled |= !s.label.is_empty();
        match s.style {
            Style::Points(size) => {
                let a = chart
                    .draw_series(markers.iter().map(|&p| Circle::new(p, size, c.filled())))
                    .map_err(err)?;
                if !s.label.is_empty() {
                    let r = size.clamp(4, 8) as i32;
                    a.label(label)
                        .legend(move |(x, y)| Circle::new((x + 13, y), r, c.filled()));
                }
            }
            Style::Dashed => {
                let a = chart
                    .draw_series(
                        runs.iter()
                            .map(|r| DashedPathElement::new(r.clone(), 12, 7, line_style)),
                    )
                    .map_err(err)?;
                if !s.label.is_empty() {
                    a.label(label).legend(move |(x, y)| {
                        DashedPathElement::new(vec![(x, y), (x + 26, y)], 8, 5, line_style)
                    });
                }
            }
            Style::Line | Style::LinePoints(_) => {
                let a = chart
                    .draw_series(runs.iter().map(|r| PathElement::new(r.clone(), line_style)))
                    .map_err(err)?;
                if s.label.is_empty() {
                    continue;
                }
                if let Style::LinePoints(size) = s.style {
                    let r = size.clamp(4, 8) as i32;
                    a.label(label).legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (26, 0)], line_style)
                            + Circle::new((13, 0), r, c.filled())
                    });
                } else {
                    a.label(label).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 26, y)], line_style)
                    });
                }
            }
        }
    }
    if labelled {
        if let Some(pos) = legend_position(panel.legend) {
            chart
                .configure_series_labels()
                .position(pos)
                .margin(12)
                .legend_area_size(34)
                .label_font(font(LEGEND_PX))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .draw()
                .map_err(err)?;
        }
    }
    Ok(())
}

fn draw_grid<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    grid: &CategoryGrid,
) -> std::result::Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing failed: {e}");
    let x = panel.x_range.unwrap_or(grid.x_extent);
    let y = panel.y_range.unwrap_or(grid.y_extent);
    let mut chart = chart_builder(area, panel)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(err)?;
    let (dx, dy) = grid.cell_size();
    let rect = |i: usize, j: usize| {
        let x0 = grid.x_extent.0 + i as f64 * dx;
        let y0 = grid.y_extent.0 + j as f64 * dy;
        [(x0, y0), (x0 + dx, y0 + dy)]
    };
    let cells_of = |cat: Option<usize>| {
        (0..grid.ny).flat_map(move |j| {
            (0..grid.nx).filter_map(move |i| (grid.cells[j * grid.nx + i] == cat).then_some((i, j)))
        })
    };
    // Cells first, then the mesh on top, so the grid lines stay visible.
    if grid.cells.iter().any(Option::is_none) {
        chart
            .draw_series(
                cells_of(None).map(|(i, j)| Rectangle::new(rect(i, j), MISSING_CELL.filled())),
            )
            .map_err(err)?
            .label("not computed")
            .legend(|(x, y)| Rectangle::new([(x, y - 8), (x + 18, y + 8)], MISSING_CELL.filled()));
    }
    for (k, name) in grid.categories.iter().enumerate() {
        let c = colour(k);
        chart
            .draw_series(cells_of(Some(k)).map(|(i, j)| Rectangle::new(rect(i, j), c.filled())))
            .map_err(err)?
            .label(name.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 8), (x + 18, y + 8)], c.filled()));
    }
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .axis_desc_style(font(AXIS_LABEL_PX))
        .label_style(font(TICK_PX))
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .x_labels(8)
        .y_labels(8)
        .axis_style(BLACK.mix(0.8))
        .draw()
        .map_err(err)?;
    if let Some(pos) = legend_position(panel.legend) {
        if !grid.categories.is_empty() {
            chart
                .configure_series_labels()
                .position(pos)
                .margin(12)
                .legend_area_size(34)
                .label_font(font(LEGEND_PX))
                .background_style(WHITE)
                .border_style(BLACK.mix(0.4))
                .draw()
                .map_err(err)?;
        }
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Fig 6-like: λ₁ against μ̄ for two systems, with NaN and ∞ in the data.
    pub(crate) fn line_figure() -> Figure {
        let reference: Vec<(f64, f64)> = (0..200)
            .map(|k| {
                let mu = 0.5 + 3.0 * k as f64 / 199.0;
                (mu, 0.15 * (3.0 * mu).sin() - 0.05)
            })
            .collect();
        let mut hybrid: Vec<(f64, f64)> = reference
            .iter()
            .map(|&(mu, l)| (mu, l + 0.03 * (7.0 * mu).cos()))
            .collect();
        hybrid[50].1 = f64::NAN;
        hybrid[51].0 = f64::INFINITY;
        Figure::single(
            "fig06",
            "Largest Lyapunov exponent, Ω = 1",
            Panel::xy(
                "μ̄",
                "λ₁",
                vec![
                    Series::line("reference", reference),
                    Series::line("hybrid, Kᵢ = 3", hybrid)
                        .with_colour(1)
                        .with_style(Style::Dashed),
                    Series::points("empty", Vec::new(), 3).with_colour(2),
                ],
            )
            .with_legend(Legend::LowerLeft),
        )
    }

    /// Fig 11-like: stroboscopic sections θ vs θ′, reference and hybrid.
    pub(crate) fn scatter_figure() -> Figure {
        let section = |a: f64, phase: f64| -> Vec<(f64, f64)> {
            (0..1500)
                .map(|k| {
                    let t = k as f64 * 0.618_033_988_75 * std::f64::consts::TAU + phase;
                    let r = 0.6 + 0.35 * (a * t).sin();
                    (
                        (r * 2.5 * t.cos()).rem_euclid(std::f64::consts::TAU)
                            - std::f64::consts::PI,
                        1.2 * r * t.sin(),
                    )
                })
                .collect()
        };
        let mut hyb = section(3.1, 0.4);
        hyb.push((f64::NAN, 0.0));
        Figure::new(
            "fig11",
            "Poincaré sections, μ̄ = 1.2",
            vec![
                Panel::xy(
                    "θ",
                    "θ′",
                    vec![Series::points("reference", section(3.0, 0.0), 2)],
                )
                .with_title("reference")
                .with_x_range(-std::f64::consts::PI, std::f64::consts::PI)
                .with_legend(Legend::None),
                Panel::xy(
                    "θ_c",
                    "θ_c′",
                    vec![Series::points("hybrid", hyb, 2).with_colour(1)],
                )
                .with_title("hybrid")
                .with_x_range(-std::f64::consts::PI, std::f64::consts::PI)
                .with_legend(Legend::None),
            ],
        )
    }

    /// A basin map: 3 categories and some cells not computed.
    pub(crate) fn grid_figure() -> Figure {
        let (nx, ny) = (60, 40);
        let cells = (0..nx * ny)
            .map(|c| {
                let (i, j) = (c % nx, c / nx);
                if i < 3 && j < 3 {
                    None
                } else {
                    Some(((i as f64 * 0.3).sin() + (j as f64 * 0.2).cos() + 2.0) as usize % 3)
                }
            })
            .collect();
        let grid = CategoryGrid {
            x_extent: (-std::f64::consts::PI, std::f64::consts::PI),
            y_extent: (-2.0, 2.0),
            nx,
            ny,
            cells,
            categories: vec!["rotating +".into(), "rotating −".into(), "chaotic".into()],
        };
        Figure::single(
            "basin",
            "Basins of attraction, μ̄ = 1.114",
            Panel::grid("θ(0)", "θ′(0)", grid),
        )
    }

    fn decode(path: &Path) -> image::RgbImage {
        image::open(path).expect("PNG decodes").to_rgb8()
    }

    fn variance(img: &image::RgbImage) -> f64 {
        let v: Vec<f64> = img
            .pixels()
            .map(|p| p.0.iter().map(|&c| c as f64).sum())
            .collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64
    }

    fn check_files(fig: &Figure, dir: &Path, labels: &[&str]) -> FigureFiles {
        let files = write_all(fig, dir).unwrap();
        let img = decode(&files.png);
        assert_eq!(img.dimensions(), fig.pixel_size());
        assert!(variance(&img) > 100.0, "PNG looks blank");
        let svg = std::fs::read_to_string(&files.svg).unwrap();
        assert!(svg.trim_start().starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("<text").count(), svg.matches("</text>").count());
        for l in labels {
            assert!(svg.contains(l), "SVG lacks text {l:?}");
        }
        files
    }

    /// Parse our long CSV (no quoted fields in these tests).
    fn read_csv(path: &Path) -> Vec<(String, String, f64, f64)> {
        let text = std::fs::read_to_string(path).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("panel,series,x,y"));
        lines
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                assert_eq!(f.len(), 4, "{l}");
                (
                    f[0].into(),
                    f[1].into(),
                    f[2].parse().unwrap(),
                    f[3].parse().unwrap(),
                )
            })
            .collect()
    }

    #[test]
    fn line_figure_renders_and_csv_round_trips_finite_values() {
        let dir = tempfile::tempdir().unwrap();
        let fig = line_figure();
        let files = check_files(
            &fig,
            dir.path(),
            &["μ̄", "λ₁", "reference", "hybrid, Kᵢ = 3"],
        );
        let text = std::fs::read_to_string(&files.csv).unwrap();
        assert!(
            text.contains("\"hybrid, Kᵢ = 3\""),
            "label with comma is quoted"
        );
        let rows = std::fs::read_to_string(&files.csv)
            .unwrap()
            .replace("\"hybrid, Kᵢ = 3\"", "hybrid");
        std::fs::write(dir.path().join("plain.csv"), rows).unwrap();
        let rows = read_csv(&dir.path().join("plain.csv"));
        let PanelKind::Xy(series) = &fig.panels[0].kind else {
            unreachable!()
        };
        let expected: Vec<(f64, f64)> = series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        assert_eq!(rows.len(), expected.len());
        assert_eq!(rows.len(), 398, "two NaN/inf points skipped");
        for (r, e) in rows.iter().zip(&expected) {
            assert_eq!((r.2, r.3), *e, "exact round trip");
        }
        assert!(!text.contains("NaN") && !text.contains("inf"));
    }

    #[test]
    fn two_panel_scatter_renders() {
        let dir = tempfile::tempdir().unwrap();
        let fig = scatter_figure();
        let files = check_files(&fig, dir.path(), &["θ′", "θ_c′", "reference", "hybrid"]);
        assert_eq!(fig.pixel_size(), (1600, 800));
        let rows = read_csv(&files.csv);
        assert_eq!(rows.iter().filter(|r| r.0 == "reference").count(), 1500);
        assert_eq!(rows.iter().filter(|r| r.0 == "hybrid").count(), 1500);
    }

    #[test]
    fn category_grid_renders_with_legend_and_cell_centres_in_csv() {
        let dir = tempfile::tempdir().unwrap();
        let fig = grid_figure();
        let files = check_files(&fig, dir.path(), &["θ(0)", "chaotic", "not computed"]);
        let rows = read_csv(&files.csv);
        assert_eq!(rows.len(), 60 * 40 - 9, "uncomputed cells are not written");
        let PanelKind::Grid(g) = &fig.panels[0].kind else {
            unreachable!()
        };
        assert!(rows.iter().any(|r| (r.2, r.3) == g.cell_centre(59, 39)));
        // The palette's first colour fills some cells.
        let img = decode(&files.png);
        let (r, g_, b) = PALETTE[0];
        assert!(img.pixels().any(|p| p.0 == [r, g_, b]));
    }

    #[test]
    fn log_axes_skip_non_positive_values_and_empty_figures_render() {
        let pts = vec![
            (0.0, 1.0),
            (1.0, 1e-3),
            (10.0, -1.0),
            (100.0, 1e-6),
            (1e3, 1e-8),
        ];
        let fig = Figure::single(
            "err",
            "",
            Panel::xy(
                "τ",
                "E₂",
                vec![Series::line("E₂", pts).with_style(Style::LinePoints(4))],
            )
            .with_log_x()
            .with_log_y(),
        );
        assert!(png_bytes(&fig).is_ok());
        let empty = Figure::single("empty", "nothing", Panel::xy("x", "y", Vec::new()));
        let svg = svg_string(&empty).unwrap();
        assert!(svg.contains("nothing"));
        let only_nan = Figure::single(
            "nan",
            "",
            Panel::xy(
                "x",
                "y",
                vec![Series::line("n", vec![(f64::NAN, f64::NAN)])],
            ),
        );
        assert!(png_bytes(&only_nan).is_ok());
        assert_eq!(csv_string(&only_nan), "panel,series,x,y\n");
    }

    #[test]
    fn invalid_figures_are_typed_errors() {
        let dir = tempfile::tempdir().unwrap();
        let mut bad_id = line_figure();
        bad_id.id = "../x".into();
        let mut no_panels = line_figure();
        no_panels.panels.clear();
        let mut bad_range = line_figure();
        bad_range.panels[0].x_range = Some((1.0, f64::NAN));
        let mut bad_grid = grid_figure();
        if let PanelKind::Grid(g) = &mut bad_grid.panels[0].kind {
            g.cells.pop();
        }
        for fig in [bad_id, no_panels, bad_range, bad_grid] {
            let path = dir.path().join("x.png");
            match render_png(&fig, &path) {
                Err(Error::Output { path: p, .. }) => assert_eq!(p, path),
                other => panic!("expected Output error, got {other:?}"),
            }
            assert!(!path.exists());
        }
    }

    #[test]
    fn combining_marks_move_before_their_base_for_raster_text() {
        assert_eq!(raster_text("μ\u{304} = 1.2"), "\u{304}μ = 1.2");
        assert_eq!(raster_text("\u{304}x"), "\u{304}x");
        assert_eq!(raster_text("λ₁"), "λ₁");
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(0.30000000000000004), "0.3");
        assert_eq!(tick_label(-0.5), "\u{2212}0.5");
        assert_eq!(tick_label(2500.0), "2500");
        assert_eq!(tick_label(1e-6), "1e-6");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label_on(-2.8e-17, 0.4), "0");
        assert_eq!(tick_label_on(1e-6, 1e-5), "1e-6");
    }

    /// Writes the test figures to `target/plot-preview/` for looking at by eye.
    #[test]
    #[ignore = "writes preview images into target/ for visual inspection"]
    fn preview() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/plot-preview");
        std::fs::create_dir_all(&dir).unwrap();
        let e2: Vec<(f64, f64)> = (1..=60)
            .map(|k| {
                let ki = k as f64 * 0.5;
                (ki, 0.8 / ki + 0.01 * (ki * 2.0).sin().abs())
            })
            .collect();
        let log = Figure::single(
            "fig19",
            "Hybrid-internal L2 error at τ = 1000",
            Panel::xy(
                "Kᵢ",
                "E₂ₕ(1000)",
                vec![Series::line("μ̄ = 1.2", e2).with_style(Style::LinePoints(4))],
            )
            .with_log_x()
            .with_log_y(),
        );
        for fig in [line_figure(), scatter_figure(), grid_figure(), log] {
            write_all(&fig, &dir).unwrap();
        }
    }
}
