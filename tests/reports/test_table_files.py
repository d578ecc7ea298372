"""Tables to CSV, Markdown and LaTeX, on small hand-made frames with known output."""

import pandas as pd

from reports.table_files import Table, formatted, to_csv, to_latex, to_markdown, write_tables


def _scores() -> Table:
    frame = pd.DataFrame(
        {
            "detector": ["of_dbscan", "frame-diff"],
            "F-Score": [0.12345, float("nan")],
            "frames": [3, 4],
            "ms": [1.234, 2.0],
            "tracked": [True, False],
        }
    ).set_index("detector")
    return Table("family/table1", "Scores & the 50% rule", frame)


def test_csv_keeps_fractions_with_six_decimals_and_the_named_index_as_a_column():
    assert to_csv(_scores()) == (
        "detector,F-Score,frames,ms,tracked\n"
        "of_dbscan,0.123450,3,1.234000,True\n"
        "frame-diff,,4,2.000000,False\n"
    )


def test_markdown_shows_rates_as_percentages_missing_as_a_dash_and_bools_as_words():
    lines = to_markdown(_scores()).splitlines()
    assert lines[0] == "Scores & the 50% rule" and lines[1] == ""
    header, rule, first, second = lines[2:]
    assert [c.strip() for c in header.strip("|").split("|")] == [
        "detector",
        "F-Score",
        "frames",
        "ms",
        "tracked",
    ]
    # Text left-aligned, numbers right-aligned.
    assert rule.startswith("|:---") and rule.split("|")[2].endswith(":")
    assert [c.strip() for c in first.strip("|").split("|")] == [
        "of_dbscan",
        "12.35%",  # "F-Score" matched as the rate column f_score
        "3",
        "1.23",
        "yes",
    ]
    assert [c.strip() for c in second.strip("|").split("|")] == [
        "frame-diff",
        "–",
        "4",
        "2.00",
        "no",
    ]


def test_latex_escapes_special_characters_in_caption_header_and_cells():
    tex = to_latex(_scores())
    assert "\\caption{Scores \\& the 50\\% rule}" in tex
    assert "\\begin{tabular}{lllll}" in tex
    assert "detector & F-Score & frames & ms & tracked \\\\" in tex
    assert "of\\_dbscan & 12.35\\% & 3 & 1.23 & yes \\\\" in tex
    assert "frame-diff & -- & 4 & 2.00 & no \\\\" in tex  # the en dash as TeX's --
    assert tex.startswith("\\begin{table}[ht]\n") and tex.endswith("\\end{table}\n")


def test_a_table_names_its_own_fraction_columns():
    frame = pd.DataFrame({"recall": [0.5], "share": [0.25]})
    default = formatted(Table("t", "c", frame))
    assert default.iloc[0].tolist() == ["50.00%", "0.25"]
    own = formatted(Table("t", "c", frame, fraction_columns=frozenset({"share"})))
    assert own.iloc[0].tolist() == ["0.50", "25.00%"]


def test_multi_level_columns_are_joined_and_an_unnamed_index_is_dropped():
    columns = pd.MultiIndex.from_tuples([("ocean", "recall"), ("ocean", "ms")])
    frame = pd.DataFrame([[0.5, 1.0]], columns=columns, index=[7])
    assert to_csv(Table("t", "c", frame)) == "ocean recall,ocean ms\n0.500000,1.000000\n"


def test_the_same_table_gives_the_same_bytes_and_three_files(tmp_path):
    assert to_latex(_scores()) == to_latex(_scores())
    written = write_tables([_scores()], tmp_path)
    assert [p.relative_to(tmp_path).as_posix() for p in written] == [
        "family/table1.csv",
        "family/table1.md",
        "family/table1.tex",
    ]
    assert written[0].read_text() == to_csv(_scores())
    assert written[2].read_text() == to_latex(_scores())


def test_a_tables_own_fraction_columns_match_case_insensitively_like_the_defaults():
    # As real_footage's clip summary names them: "F <clip>".
    frame = pd.DataFrame({"F V_AIRPLANE_1": [0.8], "FA/h V_BIRD_1": [30.0]})
    cells = formatted(Table("t", "c", frame, fraction_columns=frozenset({"F V_AIRPLANE_1"})))
    assert cells.iloc[0].tolist() == ["80.00%", "30.00"]
