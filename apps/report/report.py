#!/usr/bin/python3
"""report: the paper's figures and tables from trainer run directories.

    report <sweep or run dirs...> --out <dir> [--final-days 50] [--early-days 10]
           [--lambdas 0.2,0.4,0.8] [--wm-lambda [FEEDER=]LAMBDA ...]

Inputs are sweep directories (their index.csv lists the trials), run
directories (holding days.csv and config.yaml, docs/RUN_DIRECTORY.md) or any
directory with run directories below it. Runs are grouped by feeder, method
(algorithm, plus lambda for wm_sac and wm_td3) and seed; the paper's tables
and figures use the runs of safety.mode none, a "hard limits" table and figure
compare the safety modes. Writes into --out, per
feeder that has the data:

  comparison_<feeder>.png   testing reward, power loss and violation rate per
                            day of MBO, WMBO, SAC, WM-SAC-W, WM-SAC (one lambda)
                            and TD3 variants (the paper's comparison figure)
  lambda_<feeder>.png       critic loss, training reward, testing reward and
                            training - testing over the final days against lambda
  lambda_days_<feeder>.png  the day-by-day testing curves of selected lambdas
  error_<feeder>.png        MBO - method over the final days (reward, loss,
                            violation rate), seeds as spread
  hard_limits_<feeder>.png  with runs of safety.mode projection or lagrangian
                            (docs/SAFETY.md): violating testing steps and testing
                            reward per day, by method and safety mode
  summary.md                the numbers behind the figures, as markdown tables

Every number of the final-days tables is a mean over the last --final-days
days of a run (all its days when it has fewer) of days.csv's daily values:
rewards and losses are daily sums over the day's 96 steps, violation rates the
fraction of steps with a bus outside the run's voltage band (shown in %).
"Gap closed" is how much of the way from WMBO (the reference-model OPF) to MBO
(the accurate-model OPF) a method's testing reward goes, in %. The whole-run
table looks at every day instead: the first --early-days days (the random
exploration and the untrained actor), the worst day, the steps that violated
the band and by how much, and the day from which a method's testing reward
stays above WMBO's (10-day means). Seeds are shown as mean [min, max].
Uses Debian's python3-matplotlib (hence /usr/bin/python3) and the vvc package
(build/python beside build/bin): run directories are read by vvc's own reader.
"""

import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

try:  # the run directories are read by vvc's own reader (experiment/run_directory.h)
    import vvc  # noqa: E402
except ImportError:  # build/bin/report beside build/python
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "python"))
    import vvc  # noqa: E402

METHOD_ORDER = ["no_control", "mbo", "wmbo", "volt_var", "droop", "sac", "wm_sac_w", "wm_sac", "td3", "wm_td3"]
DISPLAY = {"no_control": "no control (Q = 0)", "mbo": "MBO", "wmbo": "WMBO", "volt_var": "volt-var (IEEE 1547 B)", "droop": "droop", "sac": "SAC",
           "wm_sac_w": "WM-SAC-W", "wm_sac": "WM-SAC", "td3": "TD3", "wm_td3": "WM-TD3"}
COLORS = {"no_control": "tab:cyan", "mbo": "black", "wmbo": "tab:gray", "volt_var": "tab:brown", "droop": "tab:olive", "sac": "tab:blue",
          "wm_sac_w": "tab:orange", "wm_sac": "tab:red", "td3": "tab:green", "wm_td3": "tab:purple"}
BASELINES = ("mbo", "wmbo", "volt_var", "droop")  # evaluated beside a run (days.csv's <name>_* columns)
PAPER_MODELS = {"ieee33": "R, X x 1.5", "ieee69": "R, X x 1.5", "ieee118": "R, X x 1.3",  # opf::DefaultRxScale
                "ieee13": "R, X x 1.5", "ieee34": "R, X x 1.5", "ieee37": "R, X x 1.5", "ieee123": "R, X x 1.5"}
LAMBDA_METHODS = ("wm_sac", "wm_td3")  # methods whose residual space scales with lambda
SAFETY_ORDER = ["none", "projection", "lagrangian"]  # safety.mode (docs/SAFETY.md)
SAFETY_STYLES = {"none": "-", "projection": "--", "lagrangian": ":"}
STEPS_PER_DAY = 96
# days.csv columns whose final-days mean is one of summary.yaml's result keys.
FINAL_KEYS = {"train_reward": "final_train_reward", "test_reward": "final_test_reward",
              "critic_loss": "final_critic_loss", "loss_mw": "final_loss_mw", "test_loss_mw": "final_test_loss_mw",
              "violation_rate": "final_violation_rate", "test_violation_rate": "final_test_violation_rate",
              "mbo_reward": "mbo_test_reward", "mbo_loss_mw": "mbo_test_loss_mw",
              "mbo_violation_rate": "mbo_test_violation_rate", "wmbo_reward": "wmbo_test_reward",
              "wmbo_loss_mw": "wmbo_test_loss_mw", "wmbo_violation_rate": "wmbo_test_violation_rate"}
# The paper's error ratios, SAC and WM-SAC-W against WM-SAC (its Fig. "error_result"
# and the text after it): (reward and power loss, violation rate); None: not stated.
PAPER_RATIOS = {"ieee33": ("at least 3.6", "about 6"), "ieee69": ("at least 3.6", "about 52"),
                "ieee118": ("29", None)}

REWARD_UNIT = "daily sum, MW-equivalent"
LOSS_UNIT = "daily sum of per-step loss, MW"
DAY_METRICS = [  # (days.csv column, axis label, scale)
    ("test_reward", f"testing reward ({REWARD_UNIT})", 1.0),
    ("test_loss_mw", f"power loss ({LOSS_UNIT})", 1.0),
    ("test_violation_rate", "voltage violation rate (% of steps)", 100.0),
]


class InputError(Exception):
    pass


MANIFEST = ".vvc-manifest"  # core/owned_files.h: the files vvc wrote in a directory


class OutputDir:
    """The --out directory: vvc's own (its .vvc-manifest lists what report wrote there, the
    only files report replaces), or new, or empty. Files are written whole (a temporary
    file, then a rename), never through a symbolic link. A directory holding anything else
    is refused, naming it; one of an earlier report (PNG figures and a summary.md of its
    own) is taken over."""

    KIND = "report"

    def __init__(self, path):
        self.path = path
        if os.path.lexists(path) and not os.path.isdir(path):
            raise InputError(f"--out {path}: not a directory")
        self.files = []
        manifest = os.path.join(path, MANIFEST)
        if os.path.lexists(manifest):
            self.files = self._read_manifest(manifest)
        elif os.path.isdir(path):
            foreign = [e for e in sorted(os.listdir(path)) if not self._earlier_report_file(e)]
            if foreign:
                shown = ", ".join(foreign[:6]) + (f" and {len(foreign) - 6} more" if len(foreign) > 6 else "")
                raise InputError(f"--out {path} holds files that vvc did not write ({shown}); report never "
                                 "replaces those: give it a new or empty directory")
            self.files = [e for e in sorted(os.listdir(path)) if e != ".lock"]
        os.makedirs(path, exist_ok=True)
        self._write_manifest()

    def _read_manifest(self, manifest):
        files, kind = [], None
        with open(manifest) as f:
            for number, line in enumerate(f, 1):
                line = line.rstrip("\n")
                if not line or line.startswith("#"):
                    continue
                key, _, value = line.partition(": ")
                if key == "kind":
                    kind = value
                elif key == "file" and "/" not in value and value not in (".", ".."):
                    files.append(value)
                else:
                    raise InputError(f"{manifest}:{number}: not a vvc manifest line")
        if kind != self.KIND:
            raise InputError(f"--out {self.path} holds a vvc {kind}, not a report: choose another directory")
        return files

    def _earlier_report_file(self, name):
        full = os.path.join(self.path, name)
        if os.path.islink(full) or not os.path.isfile(full):
            return False
        if name.endswith(".png") or name == ".lock":
            return True
        if name == "summary.md":
            with open(full, errors="replace") as f:
                return f.readline().startswith("# Report")
        return False

    def _write_manifest(self):
        text = "# vvc: the files vvc wrote in this directory; it deletes or replaces only these\n"
        text += f"kind: {self.KIND}\n" + "".join(f"file: {f}\n" for f in self.files)
        self._write(MANIFEST, text.encode())

    def _write(self, name, data):
        final = os.path.join(self.path, name)
        tmp = f"{final}.tmp.{os.getpid()}"
        if os.path.lexists(tmp):
            os.unlink(tmp)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
        try:
            with os.fdopen(fd, "wb") as f:
                if callable(data):
                    data(f)
                else:
                    f.write(data)
            os.replace(tmp, final)
        except BaseException:
            if os.path.lexists(tmp):
                os.unlink(tmp)
            raise

    def write(self, name, data):
        """Writes `name` (bytes, or a function given the open binary file) whole."""
        if name not in self.files:
            if os.path.lexists(os.path.join(self.path, name)):
                raise InputError(f"{os.path.join(self.path, name)} is there, and vvc did not write it")
            self.files.append(name)
            self._write_manifest()
        self._write(name, data)


OUTPUT = None  # the OutputDir of this report (main)


def save_figure(fig, path):
    OUTPUT.write(os.path.basename(path), lambda f: fig.savefig(f, format="png", dpi=110))


def nan_mean(values):
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return sum(vals) / len(vals) if vals else math.nan


def fmt(v):
    return "–" if v is None or not math.isfinite(v) else f"{v:.6g}"


def fmt_spread(values):
    """mean [min, max] over seeds (just the value for one seed)."""
    vals = [v for v in values if math.isfinite(v)]
    if not vals:
        return "–"
    m = sum(vals) / len(vals)
    return fmt(m) if len(vals) == 1 else f"{fmt(m)} [{fmt(min(vals))}, {fmt(max(vals))}]"


class Run:
    """One run directory, read by vvc's reader: its identity from config.yaml (the
    trainer's loader), its state and days from vvc.read_run."""

    def __init__(self, path, name):
        self.path = path
        self.name = name
        config_path = os.path.join(path, "config.yaml")
        try:
            config = vvc.load_config(config_path)
            record = vvc.read_run(path)
        except (vvc.InputError, vvc.IoError) as e:
            raise InputError(str(e))
        # A residual method on a local controller (algorithm.base) is a method of its own.
        self.algorithm = config.method if config.base == "wmbo" else f"{config.method}+{config.base}"
        self.lam = config.lambda_
        self.feeder = config.feeder if config.case_file == "" else os.path.basename(config.case_file)
        # Runs of another reference-model error or scenario shift are reported apart
        # (docs/EXPERIMENT_AXES.md): their section is named by it.
        self.feeder += experiment_label(config)
        self.seed = config.seed
        self.v_band = (config.v_min_pu, config.v_max_pu)
        self.safety = config.safety_mode  # none | projection | lagrangian (docs/SAFETY.md)
        # "running" that nobody holds was killed or crashed: the reader says interrupted.
        self.status = {"none": "unknown", "running": "running"}.get(record["state"], record["state"])
        if record["state"] == "none" and is_evaluation(path):
            self.status = "evaluation"  # trainer --evaluate writes no status.txt
        if record["state"] == "failed":
            self.status = record["status"]
        self.days = {k: [float(x) for x in v] for k, v in record["days"].items()}
        self.num_days = len(self.days.get("day", []))
        self._finals = {}

    @property
    def method(self):
        """(algorithm, lambda or None): lambda only where it changes the method."""
        return (self.algorithm, self.lam if self.algorithm.split("+")[0] in LAMBDA_METHODS else None)

    def final(self, column, final_days):
        """The mean of a days.csv column over the run's final days, as summary.yaml's
        result keys define it (vvc.final_means); other columns the same way."""
        key = FINAL_KEYS.get(column)
        if key is not None and self.days:
            if final_days not in self._finals:
                self._finals[final_days] = vvc.final_means(self.days, final_days)
            return self._finals[final_days][key]
        values = self.days.get(column, [])
        return nan_mean(values[-final_days:]) if values else math.nan

    def series(self, column):
        return self.days.get(column, [])

    def summary_value(self, key):
        """A number of the run's summary.yaml (nan when absent)."""
        try:
            value = vvc.read_summary(self.path).get(key, math.nan)
        except (vvc.InputError, vvc.IoError, OSError):
            return math.nan
        return float(value) if isinstance(value, (int, float)) else math.nan

    def final_multiplier(self):
        vals = [v for v in self.series("multiplier") if math.isfinite(v)]
        return vals[-1] if vals else math.nan

    def first(self, column, days):
        values = self.days.get(column, [])
        return nan_mean(values[:days]) if values else math.nan

    def worst_day(self, column):
        vals = [v for v in self.series(column) if math.isfinite(v)]
        return min(vals) if vals else math.nan

    def violating_steps(self, column="test_violation_rate", last_days=None):
        """Steps outside the band (testing by default) over the whole run or its last days
        (daily rate x steps per day)."""
        series = self.series(column)
        if last_days is not None:
            series = series[-last_days:]
        vals = [v for v in series if math.isfinite(v)]
        return round(sum(vals) * STEPS_PER_DAY) if vals else math.nan

    def largest_excursion(self):
        """The largest testing distance outside the band over the run, pu (0 when inside)."""
        lo, hi = self.v_band
        out = [0.0]
        out += [lo - v for v in self.series("test_vmin") if math.isfinite(v)]
        out += [v - hi for v in self.series("test_vmax") if math.isfinite(v)]
        return max(out) if self.series("test_vmax") else math.nan

    def day_above(self, reference, window=10):
        """The first day d from which every window-day mean of the testing reward
        is above `reference`'s over the same days, by more than 1e-6 relative
        (None if never)."""
        mine, ref = self.series("test_reward"), reference.series("test_reward")
        n = min(len(mine), len(ref))
        if n < window:
            return None
        def is_above(d):  # by more than float noise (WM-SAC at λ = 0 is WMBO to ~1e-8)
            r = nan_mean(ref[d:d + window])
            return nan_mean(mine[d:d + window]) > r + 1e-6 * max(1.0, abs(r))
        above = [is_above(d) for d in range(n - window + 1)]
        if not above[-1]:
            return None
        d = len(above) - 1
        while d > 0 and above[d - 1]:
            d -= 1
        return d


class BaselineView(Run):
    """A baseline evaluated beside a run (days.csv's mbo_*, wmbo_*, volt_var_* or droop_*
    columns, run.baselines), seen as a run of that method: testing (= training) reward,
    loss and violation rate per day. Stands in for MBO / WMBO runs a report
    was not given, so that one run's figure still shows where it stands."""

    # Each view column and the runs' columns it stands for (testing = training).
    SERIES = (("reward", ("train_reward", "test_reward")), ("loss_mw", ("loss_mw", "test_loss_mw")),
              ("violation_rate", ("violation_rate", "test_violation_rate")))

    def __init__(self, run, algorithm):  # noqa: super().__init__ reads files; a view reads none
        self.take(run, f"{run.name} [{DISPLAY[algorithm]} baseline]", algorithm, run.days.get("day", []),
                  lambda suffix: run.days.get(f"{algorithm}_{suffix}", []), run.num_days)

    def take(self, run, name, algorithm, days, series, num_days):
        """The view of `run` named `name`: its days, and series(suffix) for each of SERIES."""
        self.path = run.path
        self.name = name
        self.algorithm = algorithm
        self.lam = 0.0
        self.feeder = run.feeder
        self.seed = run.seed
        self.v_band = run.v_band
        self.safety = run.safety
        self.status = run.status
        self.days = {"day": days}
        for suffix, columns in self.SERIES:
            for column in columns:
                self.days[column] = series(suffix)
        self.num_days = num_days
        self._finals = {}

    @staticmethod
    def available(run, algorithm):
        return any(math.isfinite(v) for v in run.days.get(f"{algorithm}_reward", []))


class NoControlView(BaselineView):
    """Every set-point held at 0 on a run's own days (scripts/no_control_days.py writes
    <run dir>/no_control_days.csv): the reference on a feeder without an OPF."""

    FILE = "no_control_days.csv"

    def __init__(self, run):  # noqa: super().__init__ reads a run's columns; this reads the file
        with open(os.path.join(run.path, self.FILE), newline="") as f:
            rows = list(csv.DictReader(f))[: run.num_days]
        self.take(run, f"{run.name} [no control]", "no_control", [float(r["day"]) for r in rows],
                  lambda column: [float(r[column]) for r in rows], len(rows))

    @staticmethod
    def available(run):
        return os.path.exists(os.path.join(run.path, NoControlView.FILE))


def find_runs(inputs):
    runs = []
    for top in inputs:
        if not os.path.isdir(top):
            raise InputError(f"{top}: not a directory")
        index = os.path.join(top, "index.csv")
        if os.path.isfile(index):
            with open(index, newline="") as f:
                for row in csv.DictReader(f):
                    run_dir = os.path.join(top, row["run_dir"])
                    if os.path.isfile(os.path.join(run_dir, "days.csv")):
                        runs.append(Run(run_dir, row["trial"]))
            continue
        if os.path.isfile(os.path.join(top, "days.csv")):
            runs.append(Run(top, os.path.basename(os.path.normpath(top))))
            continue
        found = False
        for root, dirs, files in os.walk(top):
            dirs[:] = sorted(d for d in dirs if d not in ("checkpoint", "warmup", "refcache", "logs"))
            if "days.csv" in files and "config.yaml" in files:
                runs.append(Run(root, os.path.relpath(root, top)))
                found = True
                dirs[:] = []
        if not found:
            raise InputError(f"{top}: no index.csv, days.csv or run directories below it")
    return runs


def is_evaluation(path):
    """A `trainer --evaluate` output: its summary.yaml names the run it evaluated."""
    try:
        with open(os.path.join(path, "summary.yaml"), encoding="utf-8") as f:
            return any(line.startswith("evaluation_of:") for line in f)
    except OSError:
        return False


def method_label(method):
    algorithm, lam = method
    name, _, base = algorithm.partition("+")
    label = DISPLAY.get(name, name) + (f" on {DISPLAY.get(base, base)}" if base else "")
    return label + (f" (λ={lam:g})" if lam is not None else "")


def experiment_label(config):
    """What sets a run's experiment apart from the paper's on its feeder: a reference-model
    error other than the built-in feeder's R/X factor (for a case file: other than a uniform
    factor), a load or PV scale, a topology that changes ("" for none)."""
    parts = []
    model = config.reference_model
    uniform = model.startswith("R, X x ") and ";" not in model
    if model and model != PAPER_MODELS.get(config.feeder) and (config.feeder or not uniform):
        parts.append(f"reference model: {model}")
    if config.load_scale != 1.0:
        parts.append(f"loads x {config.load_scale:g}")
    if config.pv_scale != 1.0:
        parts.append(f"PV x {config.pv_scale:g}")
    if config.topology:
        parts.append(f"topology {config.topology}")
    return f" [{'; '.join(parts)}]" if parts else ""


def method_sort_key(method):
    algorithm, lam = method
    rank = METHOD_ORDER.index(algorithm) if algorithm in METHOD_ORDER else len(METHOD_ORDER)
    return (rank, algorithm, lam if lam is not None else -1.0)


def plot_days(ax, runs, column, scale, label, color, linestyle="-", first_day=0):
    """Mean over seeds per day (up to the shortest run), min-max band; from first_day on."""
    n = min(len(r.series(column)) for r in runs)
    if n <= first_day:
        return
    days = list(range(first_day, n))
    per_day = [[r.series(column)[d] * scale for r in runs] for d in days]
    mean = [nan_mean(v) for v in per_day]
    ax.plot(days, mean, color=color, linestyle=linestyle, linewidth=1.2, label=label)
    if len(runs) > 1:
        lo = [min((x for x in v if math.isfinite(x)), default=math.nan) for v in per_day]
        hi = [max((x for x in v if math.isfinite(x)), default=math.nan) for v in per_day]
        ax.fill_between(days, lo, hi, color=color, alpha=0.2, linewidth=0)


def day_figure(path, title, curves, zoom_days=0):
    """curves: list of (label, color, linestyle, runs). Three panels side by side
    over the whole run; with zoom_days, a second row over the last zoom_days days
    (where the early exploration no longer sets the scale)."""
    days = max(min(len(r.series("test_reward")) for r in runs) for _, _, _, runs in curves)
    zoom = 0 < zoom_days < days
    fig, grid = plt.subplots(2 if zoom else 1, 3, figsize=(15, 8.0 if zoom else 4.2), squeeze=False)
    rows = [(grid[0], 0, "training day")]
    if zoom:
        rows.append((grid[1], days - zoom_days, f"training day (final {zoom_days} days, zoomed)"))
    for axes, first_day, xlabel in rows:
        for ax, (column, ylabel, scale) in zip(axes, DAY_METRICS):
            for label, color, linestyle, runs in curves:
                plot_days(ax, runs, column, scale, label, color, linestyle, first_day)
            ax.set_xlabel(xlabel)
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
    grid[0][0].legend(fontsize=9, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


class FeederReport:
    def __init__(self, feeder, runs, args):
        self.feeder = feeder
        self.runs = runs
        self.args = args
        # The paper's comparison: the runs of its own method (safety.mode none); the
        # hard-limits table and figure compare the safety modes (docs/SAFETY.md).
        self.by_method = {}
        for r in runs:
            if r.safety == "none":
                self.by_method.setdefault(r.method, []).append(r)
        self.by_safety = {}
        for r in runs:
            self.by_safety.setdefault((r.method, r.safety), []).append(r)
        self.has_safety = any(r.safety != "none" for r in runs)
        self.notes = []
        having = [r for r in runs if r.safety == "none" and NoControlView.available(r)]
        if having:
            self.by_method[("no_control", None)] = [NoControlView(max(having, key=lambda r: r.num_days))]
        for baseline in BASELINES:  # from the runs' own baseline columns when no such run was given
            if (baseline, None) in self.by_method:
                continue
            having = [r for r in runs if BaselineView.available(r, baseline)]
            if having:
                longest = max(having, key=lambda r: r.num_days)
                self.by_method[(baseline, None)] = [BaselineView(longest, baseline)]
                self.notes.append(f"{DISPLAY[baseline]} is the baseline evaluated beside run {longest.name} "
                                  f"on the same steps (its days.csv's {baseline}_* columns), not a run of its own.")
        self.lambdas = sorted({r.lam for r in runs if r.algorithm == "wm_sac"})
        self.figures = []  # (file, description)
        self.wm_lam = self.choose_wm_lambda()

    def final(self, runs, column, scale=1.0):
        return [r.final(column, self.args.final_days) * scale for r in runs]

    def gap_closed(self, rewards):
        """% of the WMBO -> MBO testing-reward gap that each reward closes (nan without both)."""
        if ("mbo", None) not in self.by_method or ("wmbo", None) not in self.by_method:
            return [math.nan for _ in rewards]
        mbo = nan_mean(self.final(self.by_method[("mbo", None)], "test_reward"))
        wmbo = nan_mean(self.final(self.by_method[("wmbo", None)], "test_reward"))
        return [vvc.gap_closed_percent(r, wmbo, mbo) for r in rewards]  # the trainer's rule

    def choose_wm_lambda(self):
        """The WM-SAC lambda of the comparison: --wm-lambda, else the best final test reward."""
        if not self.lambdas:
            return None
        chosen = self.args.wm_lambda.get(self.feeder, self.args.wm_lambda.get(None))
        if chosen is not None:
            match = [lam for lam in self.lambdas if abs(lam - chosen) < 1e-9]
            if match:
                self.notes.append(f"WM-SAC is shown at λ = {match[0]:g} (--wm-lambda).")
                return match[0]
            self.notes.append(f"--wm-lambda {chosen:g}: no WM-SAC run with it; using the best λ instead.")
        best = max(self.lambdas,
                   key=lambda lam: nan_mean(self.final(self.by_method[("wm_sac", lam)], "test_reward")))
        if len(self.lambdas) > 1:
            self.notes.append(f"WM-SAC is shown at λ = {best:g}, the best final testing reward of the λ sweep.")
        return best

    def comparison_methods(self):
        lam = self.wm_lam
        methods = [m for m in self.by_method if m[0] != "wm_sac" or m[1] == lam]
        return sorted(methods, key=method_sort_key)

    def make_figures(self, out):
        methods = self.comparison_methods()
        if methods:  # one method alone (SAC on a three-phase feeder, which has no OPF) is its learning curve
            f = f"comparison_{self.feeder}.png"
            # WM-SAC-W is dashed: it often lies on SAC (docs/REPRODUCTION.md).
            day_figure(os.path.join(out, f), f"{self.feeder}: testing results during training",
                       [(method_label(m), COLORS.get(m[0], None), "--" if m[0] == "wm_sac_w" else "-",
                         self.by_method[m]) for m in methods], zoom_days=self.args.final_days)
            self.figures.append((f, "testing reward, power loss and violation rate per day, by method"))
        if len(self.lambdas) >= 2:
            self.lambda_figure(out)
            self.lambda_days_figure(out)
        if ("mbo", None) in self.by_method and any(m[0] != "mbo" for m in methods):
            self.error_figure(out, [m for m in methods if m[0] != "mbo"])
        if self.has_safety:
            self.hard_limits_figure(out)

    def safety_groups(self):
        return sorted(self.by_safety, key=lambda k: (method_sort_key(k[0]), SAFETY_ORDER.index(k[1])))

    def hard_limits_figure(self, out):
        f = f"hard_limits_{self.feeder}.png"
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
        for (method, safety) in self.safety_groups():
            runs = self.by_safety[(method, safety)]
            label = f"{method_label(method)}, {safety}"
            color = COLORS.get(method[0], None)
            style = SAFETY_STYLES[safety]
            plot_days(axes[0], runs, "test_violation_rate", STEPS_PER_DAY, label, color, style)
            plot_days(axes[1], runs, "test_reward", 1.0, label, color, style)
        for ax, ylabel in zip(axes, ("testing steps outside the band (per day)", f"testing reward ({REWARD_UNIT})")):
            ax.set_xlabel("training day")
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=8, loc="best")
        fig.suptitle(f"{self.feeder}: hard voltage limits (safety.mode none, projection, lagrangian)")
        fig.tight_layout()
        save_figure(fig, os.path.join(out, f))
        plt.close(fig)
        self.figures.append((f, "violating testing steps and testing reward per day, by method and safety mode"))

    def hard_limits_lines(self):
        """The safety modes side by side: violations over the whole run and its final days,
        the largest excursion, the final reward and loss against MBO, the layer's cost."""
        fd = self.args.final_days
        mbo = self.by_method.get(("mbo", None))
        mbo_reward = nan_mean(self.final(mbo, "test_reward")) if mbo else math.nan
        mbo_loss = nan_mean(self.final(mbo, "test_loss_mw")) if mbo else math.nan
        lines = [f"### Hard limits (docs/SAFETY.md; seeds as mean [min, max])", "",
                 "| method | safety.mode | seeds | days | testing steps violating, all days "
                 f"| testing steps violating, final {fd} days | training steps violating, all days "
                 f"| largest testing excursion (pu) | testing reward, final {fd} days | vs MBO (%) "
                 f"| testing power loss (MW), final {fd} days | vs MBO (%) | layer corrects (% of steps) "
                 "| layer time (ms per step) | final multiplier |",
                 "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for key in self.safety_groups():
            runs = self.by_safety[key]
            method, safety = key
            rewards = [r.final("test_reward", fd) for r in runs]
            losses = [r.final("test_loss_mw", fd) for r in runs]
            def versus(values, ref):
                return [100.0 * (v - ref) / abs(ref) if math.isfinite(ref) and ref != 0 else math.nan for v in values]
            lines.append(
                f"| {method_label(method)} | {safety} | {len(runs)} | {min(r.num_days for r in runs)} "
                f"| {fmt_spread([r.violating_steps() for r in runs])} "
                f"| {fmt_spread([r.violating_steps(last_days=fd) for r in runs])} "
                f"| {fmt_spread([r.violating_steps('violation_rate') for r in runs])} "
                f"| {fmt_spread([r.largest_excursion() for r in runs])} "
                f"| {fmt_spread(rewards)} | {fmt_spread(versus(rewards, mbo_reward))} "
                f"| {fmt_spread(losses)} | {fmt_spread(versus(losses, mbo_loss))} "
                f"| {fmt_spread([100.0 * r.final('corrected_rate', fd) for r in runs])} "
                f"| {fmt_spread([r.summary_value('final_safety_ms') for r in runs])} "
                f"| {fmt_spread([r.final_multiplier() for r in runs])} |")
        lines += ["", "\"vs MBO\": (method − MBO) / |MBO| over the same final days, MBO being the paper's method "
                  "(safety.mode none, the OPF on the accurate model). Layer columns: – where there is no layer.", ""]
        return lines

    def lambda_rows(self):
        rows = []
        for lam in self.lambdas:
            runs = self.by_method[("wm_sac", lam)]
            train = self.final(runs, "train_reward")
            test = self.final(runs, "test_reward")
            rows.append({"lambda": lam, "seeds": len(runs), "critic_loss": self.final(runs, "critic_loss"),
                         "train_reward": train, "test_reward": test,
                         "gap": [a - b for a, b in zip(train, test)], "closed": self.gap_closed(test),
                         "early": [r.first("test_reward", self.args.early_days) for r in runs]})
        return rows

    def lambda_figure(self, out):
        rows = self.lambda_rows()
        panels = [("critic_loss", "critic loss (mean squared TD error, day mean)"),
                  ("train_reward", f"training reward ({REWARD_UNIT})"),
                  ("test_reward", f"testing reward ({REWARD_UNIT})"),
                  ("gap", "training − testing reward (MW-equivalent)")]
        fig, axes = plt.subplots(2, 2, figsize=(11, 8))
        axes = axes.ravel()
        for ax, (key, ylabel) in zip(axes, panels):
            xs, means, lo, hi = [], [], [], []
            for row in rows:
                vals = [v for v in row[key] if math.isfinite(v)]
                if not vals:
                    continue
                m = sum(vals) / len(vals)
                xs.append(row["lambda"])
                means.append(m)
                lo.append(m - min(vals))
                hi.append(max(vals) - m)
                ax.scatter([row["lambda"]] * len(vals), vals, color="tab:red", s=10, alpha=0.5, zorder=3)
            ax.errorbar(xs, means, yerr=[lo, hi], color="tab:red", marker="o", capsize=3,
                        label="WM-SAC: mean, seeds as dots, min–max bars")
            ax.set_xlabel("λ (residual action space / full half-range)")
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=8, loc="best")
        fig.suptitle(f"{self.feeder}: WM-SAC over the final {self.args.final_days} days against λ")
        fig.tight_layout()
        f = f"lambda_{self.feeder}.png"
        save_figure(fig, os.path.join(out, f))
        plt.close(fig)
        self.figures.append((f, "critic loss, training and testing reward and their gap against λ"))

    def selected_lambdas(self):
        wanted = self.args.lambdas
        picked = [lam for lam in self.lambdas if any(abs(lam - w) < 1e-9 for w in wanted)]
        if not picked:  # up to three spread over the sweep
            n = len(self.lambdas)
            picked = sorted({self.lambdas[i] for i in (0, n // 2, n - 1)})
        return picked

    def lambda_days_figure(self, out):
        picked = self.selected_lambdas()
        cmap = plt.get_cmap("viridis")
        curves = [(f"WM-SAC λ={lam:g}", cmap(i / max(1, len(picked) - 1) * 0.85), "-",
                   self.by_method[("wm_sac", lam)]) for i, lam in enumerate(picked)]
        for ref in ("mbo", "wmbo"):
            if (ref, None) in self.by_method:
                curves.append((DISPLAY[ref], COLORS[ref], "--", self.by_method[(ref, None)]))
        f = f"lambda_days_{self.feeder}.png"
        day_figure(os.path.join(out, f), f"{self.feeder}: WM-SAC testing results for selected λ", curves,
                   zoom_days=self.args.final_days)
        self.figures.append((f, "day-by-day testing curves for λ = " + ", ".join(f"{lam:g}" for lam in picked)))

    def error_rows(self, methods):
        """MBO - method over the final days, per seed of the method."""
        mbo = self.by_method[("mbo", None)]
        base = {key: nan_mean(self.final(mbo, col, scale)) for key, col, scale in ERROR_METRICS}
        rows = []
        for m in methods:
            runs = self.by_method[m]
            row = {"method": m, "seeds": len(runs)}
            for key, col, scale in ERROR_METRICS:
                row[key] = [base[key] - v for v in self.final(runs, col, scale)]
            # The WMBO -> MBO gap means nothing for a local controller or a method on one.
            local = m[0] in ("volt_var", "droop") or "+" in m[0]
            row["closed"] = ([math.nan] * len(runs) if local else self.gap_closed(self.final(runs, "test_reward")))
            rows.append(row)
        return rows

    def error_figure(self, out, methods):
        rows = self.error_rows(methods)
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
        labels = [method_label(r["method"]) for r in rows]
        for ax, (key, _, _), ylabel in zip(axes, ERROR_METRICS, ERROR_LABELS):
            for i, row in enumerate(rows):
                vals = [v for v in row[key] if math.isfinite(v)]
                if not vals:
                    continue
                m = sum(vals) / len(vals)
                color = COLORS.get(row["method"][0], "tab:gray")
                ax.bar(i, m, color=color, alpha=0.7, yerr=[[m - min(vals)], [max(vals) - m]], capsize=4)
                ax.scatter([i] * len(vals), vals, color="black", s=12, zorder=3)
            ax.axhline(0.0, color="black", linewidth=0.8)
            ax.set_xticks(range(len(rows)))
            ax.set_xticklabels(labels, rotation=20, ha="right")
            ax.set_ylabel(ylabel)
            ax.grid(True, axis="y", alpha=0.3)
        fig.suptitle(f"{self.feeder}: error against MBO over the final {self.args.final_days} days "
                     "(error = MBO − method; bars: mean, dots: seeds)")
        fig.tight_layout()
        f = f"error_{self.feeder}.png"
        save_figure(fig, os.path.join(out, f))
        plt.close(fig)
        self.figures.append((f, "error against MBO (reward, power loss, violation rate), seeds as spread"))

    def whole_run_lines(self):
        """Every day of the run, by method (the comparison's methods and every λ)."""
        ed = self.args.early_days
        wmbo = self.by_method.get(("wmbo", None))
        lines = ["### The whole run (testing unless said; seeds as mean [min, max])", "",
                 f"| method | seeds | days | testing reward, days 0–{ed - 1} | worst testing day "
                 "| training reward, all days | testing steps violating, all days "
                 "| largest testing excursion (pu) | above WMBO from day |",
                 "|---|---|---|---|---|---|---|---|---|"]
        for m in sorted(self.by_method, key=method_sort_key):
            runs = self.by_method[m]
            if isinstance(runs[0], BaselineView):
                continue  # a baseline column beside a run, not a run
            days = min(r.num_days for r in runs)
            above = "–"
            if wmbo and m != ("wmbo", None):
                found = [r.day_above(wmbo[0]) for r in runs]
                above = ", ".join("never" if d is None else str(d) for d in found)
            lines.append(f"| {method_label(m)} | {len(runs)} | {days} "
                         f"| {fmt_spread([r.first('test_reward', ed) for r in runs])} "
                         f"| {fmt_spread([r.worst_day('test_reward') for r in runs])} "
                         f"| {fmt_spread([nan_mean(r.series('train_reward')) for r in runs])} "
                         f"| {fmt_spread([r.violating_steps() for r in runs])} "
                         f"| {fmt_spread([r.largest_excursion() for r in runs])} | {above} |")
        lines += ["", "\"above WMBO from day\": per seed, the first day d from which every 10-day mean of the "
                  "testing reward (days d to d+9, d+1 to d+10, ...) is above WMBO's over the same days (by more than "
                  "1e-6 relative).", ""]
        return lines

    def markdown(self):
        fd = self.args.final_days
        lines = [f"## {self.feeder}", ""]
        lines += ["### Runs", "",
                  f"Means over the final {fd} days of each run (fewer when the run is shorter: see `final days`).", "",
                  "| run | method | λ | seed | status | days | final days | training reward | testing reward "
                  "| training − testing | critic loss | testing power loss (MW) | testing violation rate (%) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(self.runs, key=lambda r: (method_sort_key(r.method), r.lam, r.seed, r.name)):
            train, test = r.final("train_reward", fd), r.final("test_reward", fd)
            lam = f"{r.lam:g}" if r.method[1] is not None else "–"
            shown = method_label((r.algorithm, None)) + ("" if r.safety == "none" else f" ({r.safety})")
            lines.append(f"| {r.name} | {shown} | {lam} | {r.seed} | {r.status} "
                         f"| {r.num_days} | {min(fd, r.num_days)} | {fmt(train)} | {fmt(test)} | {fmt(train - test)} "
                         f"| {fmt(r.final('critic_loss', fd))} | {fmt(r.final('test_loss_mw', fd))} "
                         f"| {fmt(100.0 * r.final('test_violation_rate', fd))} |")
        lines.append("")
        if len(self.lambdas) >= 2:
            ed = self.args.early_days
            lines += [f"### λ sweep (WM-SAC, final {fd} days; seeds as mean [min, max])", "",
                      "| λ | seeds | critic loss | training reward | testing reward | training − testing "
                      f"| gap closed (%) | testing reward, days 0–{ed - 1} |",
                      "|---|---|---|---|---|---|---|---|"]
            for row in self.lambda_rows():
                lines.append(f"| {row['lambda']:g} | {row['seeds']} | {fmt_spread(row['critic_loss'])} "
                             f"| {fmt_spread(row['train_reward'])} | {fmt_spread(row['test_reward'])} "
                             f"| {fmt_spread(row['gap'])} | {fmt_spread(row['closed'])} "
                             f"| {fmt_spread(row['early'])} |")
            lines.append("")
        methods = [m for m in self.comparison_methods() if m[0] != "mbo"]
        if ("mbo", None) in self.by_method and methods:
            rows = self.error_rows(methods)
            lines += [f"### Error against MBO (final {fd} days; error = MBO − method; seeds as mean [min, max])", "",
                      "| method | seeds | reward error | power loss error (MW) | violation rate error (%) "
                      "| WMBO→MBO gap closed (%) |",
                      "|---|---|---|---|---|---|"]
            for row in rows:
                lines.append(f"| {method_label(row['method'])} | {row['seeds']} | {fmt_spread(row['reward'])} "
                             f"| {fmt_spread(row['loss'])} | {fmt_spread(row['violation'])} "
                             f"| {fmt_spread(row['closed'])} |")
            lines.append("")
            wm = [row for row in rows if row["method"][0] == "wm_sac"]
            others = [row for row in rows if row["method"][0] in ("sac", "wm_sac_w")]
            if wm and others:
                paper = PAPER_RATIOS.get(self.feeder)
                said = ""
                if paper:
                    said = f" (the paper on {self.feeder}: reward and power loss {paper[0]}" + (
                        f", violation rate {paper[1]}" if paper[1] else "") + ")"
                lines.append(f"Ratio of mean absolute errors, method / WM-SAC{said}:")
                lines.append("")
                for row in others:
                    parts = []
                    for key, name in (("reward", "reward"), ("loss", "power loss"), ("violation", "violation rate")):
                        num = abs(nan_mean(row[key]))
                        den = abs(nan_mean(wm[0][key]))
                        parts.append(f"{name} {fmt(num / den) if den > 0 else '∞ (WM-SAC error is 0)'}")
                    lines.append(f"- {method_label(row['method'])}: " + ", ".join(parts))
                lines.append("")
        lines += self.whole_run_lines()
        if self.has_safety:
            lines += self.hard_limits_lines()
        if self.notes:
            lines += self.notes + [""]
        if self.figures:
            lines += ["### Figures", ""] + [f"- [{f}]({f}): {d}" for f, d in self.figures] + [""]
        return lines


ERROR_METRICS = [("reward", "test_reward", 1.0), ("loss", "test_loss_mw", 1.0),
                 ("violation", "test_violation_rate", 100.0)]
ERROR_LABELS = [f"reward error ({REWARD_UNIT})", f"power loss error ({LOSS_UNIT})",
                "violation rate error (percentage points)"]


def parse_wm_lambda(items):
    out = {}
    for item in items or []:
        feeder, _, value = item.rpartition("=")
        try:
            out[feeder or None] = float(value)
        except ValueError:
            raise InputError(f"--wm-lambda {item}: expected LAMBDA or FEEDER=LAMBDA")
    return out


def main(argv):
    parser = argparse.ArgumentParser(prog="report", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("inputs", nargs="+", help="sweep directories, run directories or folders of runs")
    parser.add_argument("--out", required=True, help="output directory (PNG figures and summary.md)")
    parser.add_argument("--final-days", type=int, default=vvc.FINAL_DAYS,
                        help=f"days averaged at the end of each run ({vvc.FINAL_DAYS})")
    parser.add_argument("--early-days", type=int, default=10,
                        help="days at the start of each run in the whole-run table (10: the 960 random steps)")
    parser.add_argument("--lambdas", default="0.2,0.4,0.8",
                        help="λ values of the day-by-day λ figure (default 0.2,0.4,0.8; others if absent)")
    parser.add_argument("--wm-lambda", action="append",
                        help="λ of WM-SAC in the comparison, LAMBDA or FEEDER=LAMBDA (default: the best one)")
    args = parser.parse_args(argv)
    try:
        if args.final_days < 1:
            raise InputError("--final-days must be >= 1")
        if args.early_days < 1:
            raise InputError("--early-days must be >= 1")
        try:
            args.lambdas = [float(x) for x in args.lambdas.split(",") if x.strip()]
        except ValueError:
            raise InputError(f"--lambdas {args.lambdas}: expected numbers separated by commas")
        args.wm_lambda = parse_wm_lambda(args.wm_lambda)
        runs = find_runs(args.inputs)
        if not runs:
            raise InputError("no run directories with days.csv in " + ", ".join(args.inputs))
        global OUTPUT
        OUTPUT = OutputDir(args.out)
    except InputError as e:
        print(f"report: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"report: error: --out {args.out}: {e.strerror or e}", file=sys.stderr)
        return 2
    try:
        feeders = {}
        for r in runs:
            feeders.setdefault(r.feeder, []).append(r)
        lines = ["# Report", "", "Made by `report` from " + ", ".join(f"`{p}`" for p in args.inputs) + f": {len(runs)} runs.",
                 "Rewards and power losses are daily sums over the day's 96 steps (reward in MW-equivalent: "
                 "−loss − c_v·violation); violation rates are the % of steps with a bus outside [0.95, 1.05] pu; "
                 "testing = the deterministic policy evaluated on the training state at every step.", ""]
        figures = []
        for feeder in sorted(feeders):
            report = FeederReport(feeder, feeders[feeder], args)
            report.make_figures(args.out)
            lines += report.markdown()
            figures += [f for f, _ in report.figures]
        summary = os.path.join(args.out, "summary.md")
        OUTPUT.write("summary.md", "\n".join(lines).encode())
    except (InputError, OSError) as e:
        print(f"report: error: {e}", file=sys.stderr)
        return 2
    print(f"report: {len(runs)} runs -> {summary}")
    for f in figures:
        print(f"report: figure {os.path.join(args.out, f)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
