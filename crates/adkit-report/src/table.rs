//! Plain tables rendered as aligned text, Markdown or CSV.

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

    /// GitHub-flavoured Markdown.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("**{}**\n\n| {} |\n|", self.title, self.headers.join(" | "));
        for i in 0..self.headers.len() {
            s.push_str(if i == 0 { ":---|" } else { "---:|" });
        }
        s.push('\n');
        for r in &self.rows {
            s.push_str(&format!("| {} |\n", r.join(" | ")));
        }
        for n in &self.notes {
            s.push_str(&format!("\n{n}\n"));
        }
        s
    }
}

/// Builds CSV text from a header and numeric columns of equal length.
pub fn csv_columns(header: &[String], columns: &[&[f64]], comment: &str) -> String {
    let n = columns.iter().map(|c| c.len()).max().unwrap_or(0);
    let mut s = String::with_capacity(n * columns.len() * 14);
    for line in comment.lines() {
        s.push_str("# ");
        s.push_str(line);
        s.push('\n');
    }
    s.push_str(&header.join(","));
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
        let c = csv_columns(
            &["t_s".into(), "v".into()],
            &[&[0.0, 1.0], &[2.0, 3.0]],
            "c",
        );
        assert_eq!(c.lines().nth(2).unwrap(), "0.000000000,2.000000000");
    }
}
