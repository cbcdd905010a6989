"""The Markdown tables of the generated reports: header and rows from one list of columns."""

import pytest

from markdown_tables import ragged, tables
from tadmp.eval.markdown import table


def test_a_table_has_as_many_cells_in_each_row_as_its_header():
    lines = table(["a", "b", "c"], [[1, 2, 3], ["x", "y", "z"]])
    (_, header, rows), = tables("\n".join(lines))
    assert header == ["a", "b", "c"]
    assert rows == [["1", "2", "3"], ["x", "y", "z"]]


def test_a_row_with_another_number_of_cells_is_refused_naming_it():
    with pytest.raises(ValueError, match=r"row 1 .* 2 cells for 3 columns"):
        table(["a", "b", "c"], [[1, 2, 3], [1, 2]])


def test_a_pipe_inside_a_cell_does_not_split_it():
    text = "\n".join(table(["detector", "AUC"], [["|F| over the largest", "1.000"]]))
    assert ragged(text) == []
    (_, _, rows), = tables(text)
    assert rows[0][0] == r"\|F\| over the largest"


def test_the_reader_finds_a_ragged_table():
    text = "| a | b |\n|---|---|\n| 1 | 2 | 3 |\n"
    assert ragged(text) == [(1, ["a", "b"], ["1", "2", "3"])]
