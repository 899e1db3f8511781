"""What scripts/plot-phi and scripts/plot-analysis share (needs matplotlib; import it
explicitly, `import demq.plotting`, the reader itself does not): one style, one colour per
Gamma, groups that never mix N, I or P, means over seeds with their min-max band, the
t_w axis that shows t_w = 0, and saving in the format asked for.

Nothing here reads a file or decides where one is written.
"""
import os
import sys

import numpy as np

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
except ImportError as e:
    raise ImportError("%s; the plots need Debian's python3-matplotlib (apt-get install "
                      "python3-matplotlib) and /usr/bin/python3" % e) from None

FORMATS = ("png", "pdf", "svg")
STYLE = {"font.size": 9, "axes.titlesize": 9, "axes.labelsize": 10, "legend.fontsize": 7,
         "xtick.labelsize": 8, "ytick.labelsize": 8, "lines.linewidth": 1.2,
         "legend.frameon": False, "savefig.bbox": "tight", "savefig.pad_inches": 0.04,
         "pdf.fonttype": 42, "mathtext.fontset": "dejavusans"}
BAND_ALPHA = 0.22
plt.rcParams.update(STYLE)


def fmt_num(x):
    """A parameter as a talk would print it: 0.1, 0.05, 4e-3 -> 0.004, 2e-4 -> 0.0002."""
    return "%g" % x


def group_label(n, inertial, pressure):
    return r"$N$ = %d, $I$ = %s, $P$ = %s" % (n, fmt_num(inertial), fmt_num(pressure))


class GammaColours:
    """One colour per Gamma, the same in every panel and figure of a run (viridis, small
    Gamma dark), as the paper's colour code in Gamma."""

    def __init__(self, gammas):
        self.gammas = sorted(set(float(g) for g in gammas))
        cmap = plt.get_cmap("viridis")
        k = max(len(self.gammas) - 1, 1)
        self._c = {g: cmap(0.78 * i / k) for i, g in enumerate(self.gammas)}

    def __call__(self, gamma):
        return self._c[float(gamma)]


def seed_stats(series):
    """Mean, min and max over seeds of equally long 1-D arrays (NaN where a seed has NaN:
    a mean over fewer seeds would jump where one seed's values stop)."""
    a = np.vstack(series)
    with np.errstate(invalid="ignore"):
        return a.mean(axis=0), a.min(axis=0), a.max(axis=0)


def common_length(series, what):
    """The series cut to the shortest one (a running job has fewer cycles), said on stderr."""
    n = min(len(s) for s in series)
    if any(len(s) != n for s in series):
        print("note: %s: seeds have %s frames; the mean stops at the shortest"
              % (what, "..".join(str(k) for k in (n, max(len(s) for s in series)))),
              file=sys.stderr)
    return [np.asarray(s[:n], dtype=float) for s in series]


def mean_band(ax, x, series, colour, label, band=True, **kw):
    """The mean over seeds as a line, and (several seeds) the min-max band around it."""
    mean, lo, hi = seed_stats(series)
    line, = ax.plot(x, mean, color=colour, label=label, **kw)
    if band and len(series) > 1:
        ax.fill_between(x, lo, hi, color=colour, alpha=BAND_ALPHA, lw=0)
    return line, mean


def tw_axis(ax, t_max):
    """A t_w axis from 0: linear between 0 and 1, logarithmic above (symlog), so that
    t_w = 0, the jammed packing, has a place on the paper's log axis."""
    ax.set_xscale("symlog", linthresh=1, linscale=0.35)
    ticks = [0, 1] + [10 ** k for k in range(1, 9) if 10 ** k <= t_max * 1.01]
    ax.set_xticks(ticks)
    ax.set_xticklabels(["0"] + [_pow10(t) for t in ticks[1:]])
    ax.set_xlim(-0.15, max(t_max * 1.15, 2))
    ax.set_xlabel(r"$t_w$ (cycles)")


def _pow10(t):
    k = int(round(np.log10(t)))
    return "1" if k == 0 else "10" if k == 1 else r"$10^{%d}$" % k


def seeds_text(counts):
    """'3 seeds' or '1-3 seeds' for the legend's title."""
    counts = sorted(set(counts))
    if counts == [1]:
        return "1 seed"
    return "%s seeds" % ("%d" % counts[0] if len(counts) == 1 else
                         "%d-%d" % (counts[0], counts[-1]))


def key_handles(has_band, extra=()):
    """Legend entries that say what the line, the band and any markers mean."""
    h = [Line2D([], [], color="0.3", label="line: mean over seeds")]
    if has_band:
        h.append(Patch(color="0.3", alpha=BAND_ALPHA + 0.1, lw=0,
                       label="band: min to max over seeds"))
    return h + list(extra)


def no_data(ax, text="no data: too few cycles"):
    """An empty panel: says why, with no ticks that would pretend a scale."""
    ax.set_xscale("linear")
    ax.set_yscale("linear")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.text(0.5, 0.5, text.replace(": ", ":\n", 1), ha="center", va="center",
            transform=ax.transAxes, color="0.4", wrap=True)


def output_path(out, fmt, default_dir=None, default_name=None):
    """The file to write and its format: --format, else the extension of --out, else png;
    an error if they disagree."""
    if out is None:
        out = os.path.join(default_dir, "%s.%s" % (default_name, fmt or "png"))
    ext = os.path.splitext(out)[1].lstrip(".").lower()
    if fmt and ext in FORMATS and ext != fmt:
        raise ValueError("--out '%s' ends in .%s but --format is %s" % (out, ext, fmt))
    if fmt is None:
        fmt = ext if ext in FORMATS else "png"
    if ext not in FORMATS:
        out = "%s.%s" % (out, fmt)
    return out, fmt


def save(fig, path, fmt, dpi):
    """Writes the figure (dpi matters for png only) and closes it."""
    fig.savefig(path, format=fmt, dpi=dpi)
    plt.close(fig)
    print("wrote", path)


def check_dpi(value):
    """An argparse type: a dpi between 50 and 1200."""
    import argparse

    try:
        v = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError("'%s' is not a number" % value) from None
    if not 50 <= v <= 1200:
        raise argparse.ArgumentTypeError("%s is not in [50, 1200]" % value)
    return v


def gamma_ticks(ax, gammas):
    """A log Gamma axis with ticks at the swept amplitudes, printed as numbers."""
    from matplotlib.ticker import FixedLocator, NullLocator

    ax.set_xscale("log")
    g = sorted(set(float(x) for x in gammas))
    ax.xaxis.set_major_locator(FixedLocator(g))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xticklabels([fmt_num(x) for x in g])
    if len(g) > 1:
        pad = (np.log(g[-1]) - np.log(g[0])) * 0.08
        ax.set_xlim(g[0] * np.exp(-pad), g[-1] * np.exp(pad))
    else:
        ax.set_xlim(g[0] / 1.3, g[0] * 1.3)
    ax.set_xlabel(r"$\Gamma$")


def gamma_handles(colours, gammas):
    """Legend entries, one per Gamma, in its colour."""
    return [Line2D([], [], color=colours(g), lw=2, label=r"$\Gamma$ = %s" % fmt_num(g))
            for g in sorted(set(float(x) for x in gammas))]


def figure_legends(fig, gamma_entries, key_entries):
    """Below the panels: a row with the colour of each Gamma, a row saying what lines, bands
    and markers mean (each wrapped to the figure's width); then the layout, leaving them
    their room."""
    width, height = fig.get_size_inches()
    y_in = 0.02
    for handles in [h for h in (key_entries, gamma_entries) if h]:
        per_entry_in = 0.9 if handles is gamma_entries else 2.0
        ncol = max(1, min(len(handles), int(width // per_entry_in)))
        nrows = -(-len(handles) // ncol)
        fig.legend(handles=handles, loc="lower center", ncol=ncol,
                   bbox_to_anchor=(0.5, y_in / height), handlelength=2.2, columnspacing=1.4)
        y_in += 0.2 * nrows + 0.06
    fig.tight_layout(rect=(0, (y_in + 0.02) / height, 1, 1))


def short_log_axes(ax, x_ticks=None):
    """Log axes spanning less than a decade get plain numbers at a few ticks (x: x_ticks if
    given; else 1, 2, 3, 5 or every digit times a power of ten), not matplotlib's crowded
    minor labels (1.2 x 10^0, 1.4 x 10^0, ...)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, LogLocator, NullFormatter

    for axis, (lo, hi), fixed in ((ax.xaxis, ax.get_xlim(), x_ticks),
                                  (ax.yaxis, ax.get_ylim(), None)):
        if lo <= 0 or hi / lo >= 10:
            continue
        if fixed is not None:
            axis.set_major_locator(FixedLocator(sorted(set(float(t) for t in fixed))))
        else:
            subs = (1, 2, 3, 5) if hi / lo >= 2.5 else (1, 2, 3, 4, 5, 6, 7, 8, 9)
            axis.set_major_locator(LogLocator(base=10, subs=subs))
        axis.set_minor_formatter(NullFormatter())
        axis.set_major_formatter(FuncFormatter(lambda v, _: "%g" % v))
