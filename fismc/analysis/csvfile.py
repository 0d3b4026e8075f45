"""The studies' ``results.csv``: a header, then one row per run, floats to 6 digits."""

import csv

__all__ = ["write_rows"]


def write_rows(path, columns, rows):
    """Write ``rows`` (dicts with every name of ``columns``) as CSV to ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "r.csv"
    >>> write_rows(path, ["run", "E_t"], [{"run": 0, "E_t": 0.0123456789}])
    >>> path.read_text()
    'run,E_t\\n0,0.0123457\\n'
    """
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(columns)
        for row in rows:
            w.writerow([f"{v:.6g}" if isinstance(v, float) else v for v in
                        (row[c] for c in columns)])  # fmt: skip
