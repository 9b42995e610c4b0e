"""Tables: aligned text for the terminal and CSV files, one implementation of each.

    text_table(["group", "count"], [["A", "2"], ["B", "10"]])
    write_csv("out/run.csv", ["group", "velocity"], [["A", 0.48]])

Text cells are strings (format numbers before); columns are two spaces apart and as wide as
their widest cell; lines carry no trailing blanks. CSV numbers keep full precision (repr of the float)."""

from __future__ import annotations


def plural(n: int, noun: str) -> str:
    """'1 swimmer', '2 swimmers'."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def text_table(header: list[str], rows: list[list[str]], *, right: bool = False, rule: bool = False) -> list[str]:
    """Lines of an aligned table: every column left-aligned, or with `right` every column
    but the first right-aligned (numbers); `rule` draws a dashed line under the header."""
    width = [max([len(h), *(len(r[j]) for r in rows)]) for j, h in enumerate(header)]

    def line(r):
        return "  ".join(c.rjust(w) if right and j else c.ljust(w) for j, (c, w) in enumerate(zip(r, width))).rstrip()

    return [line(header), *(["  ".join("-" * w for w in width)] if rule else []), *(line(r) for r in rows)]


def csv_cell(v) -> str:
    """A number with full precision; text quoted where it holds a comma, a quote or a line
    break (RFC 4180: a group may be named "A, fast")."""
    if isinstance(v, float):
        return repr(float(v))
    s = str(v)
    return f'"{s.replace(chr(34), chr(34) * 2)}"' if any(c in s for c in ',"\r\n') else s


def csv_text(header: list[str], rows) -> str:
    """Rows of numbers/strings as CSV text (numbers with full precision)."""
    lines = [",".join(header)] + [",".join(csv_cell(v) for v in row) for row in rows]
    return "\n".join(lines) + "\n"


CSV_BLOCK = 10_000  # rows formatted at a time by write_csv (a long table is never held as one string)


def write_csv(path, header: list[str], rows):
    """`csv_text` written atomically to `path`, CSV_BLOCK rows at a time."""
    from itertools import islice

    from .io import atomic_path

    rows = iter(rows)
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write(",".join(header) + "\n")
        while block := list(islice(rows, CSV_BLOCK)):
            f.write("".join(",".join(csv_cell(v) for v in row) + "\n" for row in block))
