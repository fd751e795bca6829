//! Plain tables rendered as aligned text, Markdown or CSV.

use crate::OutputFile;

/// A titled table of strings.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// Title line.
    pub title: String,
    /// Column headers.
    pub headers: Vec<String>,
    /// Rows, each as long as `headers`.
    pub rows: Vec<Vec<String>>,
    /// Notes printed under the table.
    pub notes: Vec<String>,
}

impl Table {
    /// A table with a title and headers.
    pub fn new(title: impl Into<String>, headers: &[&str]) -> Self {
        Self {
            title: title.into(),
            headers: headers.iter().map(|h| h.to_string()).collect(),
            ..Self::default()
        }
    }

    /// Appends a row.
    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    fn widths(&self) -> Vec<usize> {
        let mut w: Vec<usize> = self.headers.iter().map(|h| h.chars().count()).collect();
        for r in &self.rows {
            for (i, c) in r.iter().enumerate() {
                if i < w.len() {
                    w[i] = w[i].max(c.chars().count());
                }
            }
        }
        w
    }

    /// Aligned text: first column left, others right.
    pub fn to_text(&self) -> String {
        let w = self.widths();
        let fmt_row = |cells: &[String]| {
            cells
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    if i == 0 {
                        format!("{c:<width$}", width = w[i])
                    } else {
                        format!("{c:>width$}", width = w[i])
                    }
                })
                .collect::<Vec<_>>()
                .join("  ")
        };
        let mut s = format!("{}\n", self.title);
        let header = fmt_row(&self.headers);
        s.push_str(&header);
        s.push('\n');
        s.push_str(&"-".repeat(header.chars().count()));
        s.push('\n');
        for r in &self.rows {
            s.push_str(fmt_row(r).trim_end());
            s.push('\n');
        }
        for n in &self.notes {
            s.push_str(&format!("  {n}\n"));
        }
        s
    }

    /// GitHub-flavoured Markdown. Every title, header, cell and note is
    /// escaped ([`crate::escape::md_inline`], [`crate::escape::md_line`]).
    pub fn to_markdown(&self) -> String {
        use crate::escape::{md_inline, md_line};
        let join = |cells: &[String]| {
            cells
                .iter()
                .map(|c| md_inline(c))
                .collect::<Vec<_>>()
                .join(" | ")
        };
        let mut s = format!(
            "**{}**\n\n| {} |\n|",
            md_inline(&self.title),
            join(&self.headers)
        );
        for i in 0..self.headers.len() {
            s.push_str(if i == 0 { ":---|" } else { "---:|" });
        }
        s.push('\n');
        for r in &self.rows {
            s.push_str(&format!("| {} |\n", join(r)));
        }
        for n in &self.notes {
            s.push_str(&format!("\n{}\n", md_line(n)));
        }
        s
    }
}

/// Builds CSV text from a header and numeric columns of equal length. The
/// first line is the header (no comment lines, no byte-order mark), so
/// `numpy.genfromtxt(names=True)` and spreadsheets read it as it is; the
/// description goes into a sidecar file ([`csv_files`]).
pub fn csv_columns(header: &[String], columns: &[&[f64]]) -> String {
    let n = columns.iter().map(|c| c.len()).max().unwrap_or(0);
    let mut s = String::with_capacity(n * columns.len() * 14);
    s.push_str(
        &header
            .iter()
            .map(|h| crate::escape::csv_field(h))
            .collect::<Vec<_>>()
            .join(","),
    );
    s.push('\n');
    for i in 0..n {
        for (j, c) in columns.iter().enumerate() {
            if j > 0 {
                s.push(',');
            }
            if let Some(v) = c.get(i) {
                s.push_str(&format!("{v:.9}"));
            }
        }
        s.push('\n');
    }
    s
}

/// The metadata of a CSV file, as the JSON sidecar `NAME.json` beside
/// `NAME` (e.g. `covariance_no-gap.csv.json`): what the file holds, its
/// columns (units are in the names) and its row count.
pub fn csv_metadata(name: &str, header: &[String], rows: usize, description: &str) -> OutputFile {
    let v = serde_json::json!({
        "file": name,
        "description": description,
        "columns": header,
        "rows": rows,
        "generator": concat!("adkit ", env!("CARGO_PKG_VERSION")),
    });
    OutputFile::text(
        format!("{name}.json"),
        serde_json::to_string_pretty(&v).expect("JSON values serialise") + "\n",
    )
}

/// A CSV file of numeric columns ([`csv_columns`]) and its metadata sidecar
/// ([`csv_metadata`]).
pub fn csv_files(
    name: &str,
    header: &[String],
    columns: &[&[f64]],
    description: &str,
) -> [OutputFile; 2] {
    let rows = columns.iter().map(|c| c.len()).max().unwrap_or(0);
    [
        OutputFile::text(name, csv_columns(header, columns)),
        csv_metadata(name, header, rows, description),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_and_markdown() {
        let mut t = Table::new("T", &["case", "a"]);
        t.row(vec!["x".into(), "1.0".into()]);
        t.row(vec!["longer".into(), "22.5".into()]);
        let s = t.to_text();
        assert!(s.contains("\nx        1.0\n"), "{s}");
        assert!(t.to_markdown().contains("| longer | 22.5 |"));
        let c = csv_columns(&["t_s".into(), "v".into()], &[&[0.0, 1.0], &[2.0, 3.0]]);
        assert_eq!(c.lines().nth(1).unwrap(), "0.000000000,2.000000000");
    }

    #[test]
    fn markdown_escapes_every_cell() {
        let mut t = Table::new("T <b>|", &["x|y", "`a`"]);
        t.row(vec![
            "x\"><img src=x onerror=alert(1)>".into(),
            "a\nb".into(),
        ]);
        t.notes.push("# not a heading".into());
        let m = t.to_markdown();
        assert!(!m.contains("<img") && !m.contains("<b>"), "{m}");
        assert!(m.contains("| x\\|y | \\`a\\` |"), "{m}");
        assert!(
            m.contains("| x\"&gt;&lt;img src=x onerror=alert(1)&gt; | a b |"),
            "{m}"
        );
        assert!(m.contains("\n\\# not a heading\n"), "{m}");
        // Every row still has as many cells as the header.
        for l in m.lines().filter(|l| l.starts_with('|')) {
            assert_eq!(l.replace("\\|", "").matches('|').count(), 3, "{l}");
        }
    }

    #[test]
    fn csv_starts_with_the_header_and_quotes_text() {
        let [csv, meta] = csv_files(
            "x.csv",
            &["time_s".into(), "a,b".into(), "=cmd".into()],
            &[&[1.0], &[2.0], &[3.0]],
            "desc",
        );
        let text = String::from_utf8(csv.bytes).unwrap();
        assert!(text.starts_with("time_s,"), "no BOM or comment: {text:?}");
        assert_eq!(text.lines().next().unwrap(), "time_s,\"a,b\",'=cmd");
        assert_eq!(meta.name, "x.csv.json");
        let m: serde_json::Value = serde_json::from_slice(&meta.bytes).unwrap();
        assert_eq!(m["description"], "desc");
        assert_eq!(m["rows"], 1);
        assert_eq!(m["columns"][1], "a,b");
    }
}
