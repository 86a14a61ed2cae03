"""Issue 21, item 5: the table's own format. Each row ends in a row_crc32 column (a CRC-32
of the line before it), so a torn or edited line is recognised even when it keeps its
field count; a line the writer would not have written (a stray quote, a NUL) is refused;
old tables without the column are read as before."""

import csv
import io
import zlib

import pytest

from runners.sweeps.table import EpisodeTable, TableError  # noqa: E402

ROW = {
    "scenario": "stationary-object",
    "planner": "idm",
    "seed": 0,
    "status": "ok",
    "v_mean_mps": 12.5,
    "wall_s": 1.25,
}


def make_table(path, rows=4):
    with EpisodeTable.open(path) as table:
        for i in range(rows):
            table.append({**ROW, "seed": i, "episode_key": f"k{i}"})
    return path.read_bytes()


def old_table(path, rows=4):
    """A table as written before row_crc32 (the header ends with the provenance)."""
    columns = [
        "scenario",
        "planner",
        "seed",
        "episode_key",
        "status",
        "error",
        "v_mean_mps",
        "wall_s",
    ]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for i in range(rows):
        writer.writerow(["stationary-object", "idm", i, f"k{i}", "ok", "", "12.5", "1.0"])
    path.write_bytes(buffer.getvalue().encode())
    return path.read_bytes()


def keys(path):
    with EpisodeTable.open(path) as table:
        return set(table.keys)


def test_new_rows_end_in_their_crc32(tmp_path):
    data = make_table(tmp_path / "t.csv")
    header, *lines = data.decode().splitlines()
    assert header.split(",")[-1] == "row_crc32"
    for line in lines:
        body, crc = line.rsplit(",", 1)
        assert crc == f"{zlib.crc32((body + ',').encode()):08x}"


@pytest.mark.parametrize("make", [make_table, old_table], ids=["new", "old"])
@pytest.mark.parametrize(
    "damage", [b'station"ary-object', b"station\x00ary-object"], ids=["stray-quote", "nul"]
)
def test_a_stray_quote_or_nul_inside_a_field_is_reported(tmp_path, make, damage):
    out = tmp_path / "t.csv"
    data = make(out)
    lines = data.splitlines(keepends=True)
    lines[2] = lines[2].replace(b"stationary-object", damage, 1)
    out.write_bytes(b"".join(lines))
    before = out.read_bytes()
    with pytest.raises(TableError, match=r"t.csv: line 3 is malformed"):
        EpisodeTable.open(out)
    assert out.read_bytes() == before


@pytest.mark.parametrize(
    "damage", [b'station"ary-object', b"station\x00ary-object"], ids=["stray-quote", "nul"]
)
def test_a_stray_quote_or_nul_in_the_torn_last_line_is_not_kept(tmp_path, damage):
    out = tmp_path / "t.csv"
    data = make_table(out)
    last = data.rstrip(b"\n").rfind(b"\n") + 1
    tail = data[last:-1].replace(b"stationary-object", damage, 1)
    out.write_bytes(data[:last] + tail)
    assert keys(out) == {"k0", "k1", "k2"}
    assert out.read_bytes() == data[:last]


def test_a_last_line_cut_one_byte_short_is_torn_not_kept(tmp_path):
    out = tmp_path / "t.csv"
    data = make_table(out)
    out.write_bytes(data[:-2])  # the newline and the crc's last digit: same field count
    assert keys(out) == {"k0", "k1", "k2"}
    last = data.rstrip(b"\n").rfind(b"\n") + 1
    assert out.read_bytes() == data[:last]


def test_a_changed_value_in_a_complete_line_is_reported(tmp_path):
    out = tmp_path / "t.csv"
    data = make_table(out)
    out.write_bytes(data.replace(b",12.5,", b",13.5,", 1))
    with pytest.raises(TableError, match=r"line 2 is malformed.*row_crc32"):
        EpisodeTable.open(out)


def test_a_header_without_its_final_newline_is_repaired(tmp_path):
    out = tmp_path / "t.csv"
    data = make_table(out, rows=1)
    header = data[: data.index(b"\n")]
    for content in (header, old_table(tmp_path / "o.csv", rows=0)[:-1]):
        out.write_bytes(content)
        with EpisodeTable.open(out) as table:
            assert table.columns and not table.keys
        assert out.read_bytes() == content + b"\n"


def test_a_header_torn_in_its_first_write_is_emptied(tmp_path):
    out = tmp_path / "t.csv"
    data = make_table(out, rows=1)
    out.write_bytes(data[:25])
    with EpisodeTable.open(out) as table:
        assert table.columns is None
    assert out.read_bytes() == b""


@pytest.mark.parametrize("make", [make_table, old_table], ids=["new", "old"])
def test_a_table_with_a_utf8_bom_is_read_and_kept(tmp_path, make):
    out = tmp_path / "t.csv"
    data = b"\xef\xbb\xbf" + make(out)
    out.write_bytes(data)
    with EpisodeTable.open(out) as table:
        assert table.keys == {"k0", "k1", "k2", "k3"}
        table.append({**ROW, "seed": 9, "episode_key": "k9"})
    assert out.read_bytes().startswith(data) and keys(out) >= {"k9"}


@pytest.mark.parametrize("make", [make_table, old_table], ids=["new", "old"])
def test_a_header_with_an_extra_column_is_reported_as_such(tmp_path, make):
    out = tmp_path / "t.csv"
    data = make(out)
    end = data.index(b"\n")
    out.write_bytes(data[:end] + b",added" + data[end:])
    with pytest.raises(TableError) as exc:
        EpisodeTable.open(out)
    message = str(exc.value)
    assert "header" in message and "extra column" in message and "line 2" not in message
