//! One table, written as Markdown for people and as CSV for programs, from the same rows,
//! so that the two files a command writes cannot drift apart.
//!
//! The two formats want different text for the same figure: Markdown rounds it for
//! reading and shows "–" where there is nothing, CSV keeps more digits and leaves the
//! field empty. So a [`Cell`] carries both texts. And Markdown often folds several fields
//! into one readable cell (`1280x720 (ran 320x180)`) that CSV keeps apart, so a column
//! may belong to one format only ([`Table::markdown_column`], [`Table::csv_column`]).
//!
//! Used by `bench` (its tables and `--gather`), `profile --csv`, `compare` and `memory --plan`.

/// How a Markdown column is aligned: its rule is `---` or `---:` (CSV has no alignment).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    Left,
    Right,
}

/// A column: its header in each format it appears in.
#[derive(Clone, Debug)]
struct Column {
    markdown: Option<String>,
    csv: Option<String>,
    align: Align,
}

/// One cell's text in Markdown and in CSV (the same text unless made with [`Cell::new`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Cell {
    markdown: String,
    csv: String,
}

/// What Markdown shows for a figure that is not there (CSV leaves the field empty).
pub const NOTHING: &str = "–";

impl Cell {
    /// Different text in each format.
    pub fn new(markdown: impl Into<String>, csv: impl Into<String>) -> Cell {
        Cell { markdown: markdown.into(), csv: csv.into() }
    }

    /// The same text in both formats.
    pub fn text(value: impl std::fmt::Display) -> Cell {
        let text = value.to_string();
        Cell { markdown: text.clone(), csv: text }
    }

    /// Nothing in either format.
    pub fn empty() -> Cell {
        Cell::text("")
    }

    /// A figure with `markdown` decimals in Markdown and `csv` decimals in CSV.
    pub fn fixed(value: f64, markdown: usize, csv: usize) -> Cell {
        Cell::new(format!("{value:.markdown$}"), format!("{value:.csv$}"))
    }

    /// [`Cell::fixed`], or [`NOTHING`] in Markdown and an empty field in CSV.
    pub fn fixed_or_nothing(value: Option<f64>, markdown: usize, csv: usize) -> Cell {
        value.map_or(Cell::new(NOTHING, ""), |v| Cell::fixed(v, markdown, csv))
    }

    /// [`Cell::text`], or [`NOTHING`] in Markdown and an empty field in CSV.
    pub fn text_or_nothing(value: Option<impl std::fmt::Display>) -> Cell {
        value.map_or(Cell::new(NOTHING, ""), Cell::text)
    }
}

/// Rows of cells under a header, in column order.
#[derive(Clone, Debug, Default)]
pub struct Table {
    columns: Vec<Column>,
    rows: Vec<Row>,
}

#[derive(Clone, Debug)]
struct Row {
    cells: Vec<Cell>,
    /// False for a row that only the CSV has (such as `bench --table shape`'s ratios,
    /// which its Markdown shows in a table of their own).
    in_markdown: bool,
}

impl Table {
    pub fn new() -> Table {
        Table::default()
    }

    /// A column in both formats.
    pub fn column(self, markdown: &str, csv: &str, align: Align) -> Table {
        self.with(Some(markdown), Some(csv), align)
    }

    /// A column that only the Markdown has.
    pub fn markdown_column(self, header: &str, align: Align) -> Table {
        self.with(Some(header), None, align)
    }

    /// A column that only the CSV has.
    pub fn csv_column(self, header: &str) -> Table {
        self.with(None, Some(header), Align::Left)
    }

    /// How many columns the table has, in both formats together (what a row holds).
    pub fn column_count(&self) -> usize {
        self.columns.len()
    }

    fn with(mut self, markdown: Option<&str>, csv: Option<&str>, align: Align) -> Table {
        let (markdown, csv) = (markdown.map(str::to_owned), csv.map(str::to_owned));
        self.columns.push(Column { markdown, csv, align });
        self
    }

    /// Appends a row: one cell per column, in column order (a cell of a one-format
    /// column is only written in that format).
    ///
    /// # Panics
    /// If the row has not one cell per column (a bug in the caller, not bad input).
    pub fn row(&mut self, cells: impl IntoIterator<Item = Cell>) {
        self.push(cells, true);
    }

    /// Appends a row that only the CSV has.
    pub fn csv_row(&mut self, cells: impl IntoIterator<Item = Cell>) {
        self.push(cells, false);
    }

    fn push(&mut self, cells: impl IntoIterator<Item = Cell>, in_markdown: bool) {
        let cells: Vec<Cell> = cells.into_iter().collect();
        assert_eq!(cells.len(), self.columns.len(), "a row needs one cell per column");
        self.rows.push(Row { cells, in_markdown });
    }

    /// The Markdown rows: the header, the alignment rule, one line per row.
    pub fn markdown(&self) -> String {
        let kept = self.kept(|c| c.markdown.as_deref());
        let mut out = markdown_line(kept.iter().map(|&(_, header)| header));
        // `|---|---:|`, without the cells' spaces, as the tables in docs/ are written.
        for &(i, _) in &kept {
            out += match self.columns[i].align {
                Align::Left => "|---",
                Align::Right => "|---:",
            };
        }
        out += "|\n";
        for row in self.rows.iter().filter(|r| r.in_markdown) {
            out += &markdown_line(kept.iter().map(|&(i, _)| row.cells[i].markdown.as_str()));
        }
        out
    }

    /// The CSV: the header, then one line per row, fields quoted where they must be.
    pub fn csv(&self) -> String {
        let kept = self.kept(|c| c.csv.as_deref());
        let mut out = csv_line(kept.iter().map(|&(_, header)| header));
        for row in &self.rows {
            out += &csv_line(kept.iter().map(|&(i, _)| row.cells[i].csv.as_str()));
        }
        out
    }

    /// The columns of one format: their indices and that format's headers.
    fn kept(&self, header: impl Fn(&Column) -> Option<&str>) -> Vec<(usize, &str)> {
        self.columns.iter().enumerate().filter_map(|(i, c)| header(c).map(|h| (i, h))).collect()
    }
}

/// `| a | b |`: an empty cell is `| |`, and a `|` inside a cell is escaped so that it
/// does not split the cell.
fn markdown_line<'a>(cells: impl Iterator<Item = &'a str>) -> String {
    let mut line = String::from("|");
    for cell in cells {
        if !cell.is_empty() {
            line.push(' ');
            line += &cell.replace('|', "\\|");
        }
        line += " |";
    }
    line.push('\n');
    line
}

fn csv_line<'a>(fields: impl Iterator<Item = &'a str>) -> String {
    let mut line = fields.map(csv_field).collect::<Vec<_>>().join(",");
    line.push('\n');
    line
}

/// A CSV field (RFC 4180): quoted when it holds a comma, a quote or a line break, its
/// quotes doubled.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Table {
        let mut t = Table::new()
            .column("name", "name", Align::Left)
            .markdown_column("size", Align::Left)
            .csv_column("width")
            .csv_column("height")
            .column("ms", "ms", Align::Right);
        t.row([Cell::text("a"), Cell::text("2x1"), Cell::text(2), Cell::text(1), Cell::fixed(1.23456, 1, 3)]);
        t.row([
            Cell::text("b"),
            Cell::empty(),
            Cell::empty(),
            Cell::empty(),
            Cell::fixed_or_nothing(None, 1, 3),
        ]);
        t.csv_row([Cell::text("total"), Cell::empty(), Cell::empty(), Cell::empty(), Cell::text(9)]);
        t
    }

    #[test]
    fn markdown_has_the_alignment_rule_and_only_its_columns_and_rows() {
        assert_eq!(
            sample().markdown(),
            "| name | size | ms |\n|---|---|---:|\n| a | 2x1 | 1.2 |\n| b | | – |\n"
        );
    }

    #[test]
    fn csv_has_only_its_columns_and_every_row() {
        assert_eq!(sample().csv(), "name,width,height,ms\na,2,1,1.235\nb,,,\ntotal,,,9\n");
    }

    #[test]
    fn csv_quotes_commas_quotes_and_line_breaks() {
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(csv_field("two\nlines"), "\"two\nlines\"");
        assert_eq!(csv_field("plain"), "plain");
        let mut t = Table::new().column("label", "label", Align::Left).column("n", "n", Align::Right);
        t.row([Cell::text("K = 1, odd"), Cell::text(1)]);
        t.row([Cell::text("say \"hi\""), Cell::text(2)]);
        assert_eq!(t.csv(), "label,n\n\"K = 1, odd\",1\n\"say \"\"hi\"\"\",2\n");
    }

    #[test]
    fn markdown_escapes_a_pipe_inside_a_cell() {
        let mut t = Table::new().markdown_column("flag", Align::Left);
        t.row([Cell::text("NAME|FILE")]);
        assert_eq!(t.markdown().lines().last(), Some("| NAME\\|FILE |"));
    }

    #[test]
    #[should_panic(expected = "one cell per column")]
    fn a_row_of_the_wrong_width_is_a_bug() {
        Table::new().column("a", "a", Align::Left).row([Cell::empty(), Cell::empty()]);
    }
}
