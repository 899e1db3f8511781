"""Table: named numpy columns of one length, the reader's answer when pandas is not wanted.

A small stand-in for a DataFrame (numpy only): t["phi"] is a 1-D array, len(t) the number of
rows, t.to_frame() the pandas.DataFrame (when pandas is installed). No arithmetic, no index.
"""
import numpy as np


class Table:
    """Columns (name -> 1-D numpy array, all of one length), in insertion order."""

    def __init__(self, columns=None):
        self._cols = {}
        self._n = None
        for name, values in (columns or {}).items():
            self[name] = values

    def __setitem__(self, name, values):
        a = np.asarray(values)
        if a.ndim != 1:
            raise ValueError("column '%s': a table column is 1-D, not shape %s" % (name, a.shape))
        if self._n is not None and len(a) != self._n:
            raise ValueError("column '%s' has %d rows, the table %d" % (name, len(a), self._n))
        self._n = len(a)
        self._cols[name] = a

    def __getitem__(self, name):
        try:
            return self._cols[name]
        except KeyError:
            raise KeyError("no column '%s'; the columns are %s"
                           % (name, ", ".join(self._cols))) from None

    def __contains__(self, name):
        return name in self._cols

    def __len__(self):
        return self._n or 0

    def __iter__(self):
        return iter(self._cols)

    @property
    def columns(self):
        return list(self._cols)

    def items(self):
        return self._cols.items()

    def select(self, mask):
        """The rows where mask (a boolean array, or indices) selects."""
        return Table({k: v[mask] for k, v in self._cols.items()})

    def to_dict(self):
        """A plain dict of the columns (the arrays themselves, not copies)."""
        return dict(self._cols)

    def to_frame(self):
        """The same columns as a pandas.DataFrame (needs pandas)."""
        return pandas_module().DataFrame(self._cols)

    def __repr__(self):
        return "<demq.Table %d rows: %s>" % (len(self), ", ".join(self._cols))

    @classmethod
    def concat(cls, tables):
        """Rows of all tables, one after another; a column missing from a table is NaN there
        (-1 for an integer column, '' for a string column)."""
        tables = [t for t in tables if t.columns]
        names = []
        for t in tables:
            names += [c for c in t.columns if c not in names]
        out = cls()
        for name in names:
            parts = []
            kind = next(t[name].dtype for t in tables if name in t)
            for t in tables:
                if name in t:
                    parts.append(t[name])
                else:
                    parts.append(np.full(len(t), _missing(kind), dtype=_missing_dtype(kind)))
            out[name] = np.concatenate(parts) if parts else np.array([])
        return out


def _missing(dtype):
    if dtype.kind in "iu":
        return -1
    if dtype.kind in "US":
        return ""
    return np.nan


def _missing_dtype(dtype):
    return dtype if dtype.kind in "iuUS" else float


def pandas_module():
    """pandas, or an ImportError that says what to do."""
    try:
        import pandas
    except ImportError:
        raise ImportError("frame=True needs pandas, which is not installed (Debian: apt-get "
                          "install python3-pandas); without it the reader returns "
                          "demq.Table objects (numpy columns)") from None
    return pandas


def answer(table, frame):
    """table, or its DataFrame if frame is true."""
    return table.to_frame() if frame else table
