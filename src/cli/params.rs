//! `hybridsim params`: the parameter registry as a table or JSON.

use super::args::UsageError;
use anyhow::Result;
use clap::Args;
use hybridsim::models::{model_info, ModelInfo, MODELS};

/// Flags of `params`.
#[derive(Debug, Args)]
pub struct ParamsArgs {
    /// Only this model's parameters (default: every model).
    #[arg(long)]
    model: Option<String>,
    /// One JSON object per model instead of the table.
    #[arg(long)]
    json: bool,
}

/// The registry of `model` as a table: name, symbol, meaning, default, range.
fn table(model: &ModelInfo) -> String {
    let rows: Vec<[String; 6]> = model
        .parameters
        .iter()
        .map(|s| {
            [
                s.name.to_string(),
                s.symbol.to_string(),
                s.meaning.to_string(),
                s.default.to_string(),
                s.expected(),
                if s.affects_reference { "yes" } else { "no" }.to_string(),
            ]
        })
        .collect();
    let header = [
        "name",
        "symbol",
        "meaning",
        "default",
        "valid values",
        "reference",
    ];
    let widths: Vec<usize> = (0..6)
        .map(|c| {
            rows.iter()
                .map(|r| r[c].chars().count())
                .chain([header[c].len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: [&str; 6]| {
        let mut s = String::from(" ");
        for (c, cell) in cells.iter().enumerate() {
            s.push_str(&format!(" {cell:<w$}", w = widths[c]));
        }
        s.trim_end().to_string()
    };
    let mut out = format!("{} — {}\n", model.name, model.about);
    out.push_str(&line(header));
    out.push('\n');
    for r in &rows {
        out.push_str(&line([&r[0], &r[1], &r[2], &r[3], &r[4], &r[5]]));
        out.push('\n');
    }
    out.push_str(&choice_table(model));
    out
}

/// The choice parameters (named parts): flag, meaning, default, then each
/// option with what it is.
fn choice_table(model: &ModelInfo) -> String {
    if model.choices.is_empty() {
        return String::new();
    }
    let mut out = String::from("  choices (flag / config key, default, options):\n");
    for c in model.choices {
        out.push_str(&format!(
            "  {} / {} — {} (default {})\n",
            c.flag(),
            c.name,
            c.meaning,
            c.default
        ));
        let width = c.options.iter().map(|o| o.0.len()).max().unwrap_or(0);
        for (name, about) in c.options {
            out.push_str(&format!("    {name:<width$}  {about}\n"));
        }
    }
    out
}

/// The choice parameters as JSON, as the Python package's `params()` gives
/// them: `[{name, meaning, options: [{name, about}], default, flag}]`.
fn choices_json(model: &ModelInfo) -> Vec<serde_json::Value> {
    model.choices.iter().map(|c| c.to_json()).collect()
}

fn json(model: &ModelInfo) -> serde_json::Value {
    let parameters: Vec<serde_json::Value> = model
        .parameters
        .iter()
        .map(|s| {
            serde_json::json!({
                "name": s.name,
                "symbol": s.symbol,
                "meaning": s.meaning,
                "unit": s.unit,
                "default": s.default,
                "range": s.expected(),
                "flag": s.flag(),
                "affects_reference": s.affects_reference,
            })
        })
        .collect();
    serde_json::json!({
        "model": model.name,
        "about": model.about,
        "parameters": parameters,
        "choices": choices_json(model),
    })
}

pub fn run(a: ParamsArgs) -> Result<()> {
    let models: Vec<&ModelInfo> = match &a.model {
        Some(name) => vec![model_info(name).map_err(|e| UsageError(e.to_string()))?],
        None => MODELS.iter().collect(),
    };
    let text = if a.json {
        let list: Vec<serde_json::Value> = models.iter().map(|m| json(m)).collect();
        let mut s = serde_json::to_string_pretty(&list)?;
        s.push('\n');
        s
    } else {
        models
            .iter()
            .map(|m| table(m))
            .collect::<Vec<_>>()
            .join("\n")
    };
    super::out::print(text.as_bytes())
}
