//! Output: tables, plots, report.
