"""mrtb from Python: run trials and campaigns, load their tables, event logs and analyses as pandas
DataFrames (docs/python.md).

The functions drive the `mrtb` tool of this build as a child process, so a run behaves exactly as on
the command line (its workers, DDS processes, signals and exit codes stay out of the caller's
interpreter) and an error is the tool's own one-line message as a Python exception:

    mrtb.ConfigError   the tool's exit 2 (a bad config or option; nothing was run)
    mrtb.TrialsFailed  exit 3 (the results were written, some trials failed; .folder names them)
    mrtb.Error         anything else (the base class of both)
"""
import os
import shutil
import subprocess
import tempfile

from mrtb._events import events
from mrtb._tables import TABLES, load_campaign, load_run, read_folder

__all__ = ["Error", "ConfigError", "TrialsFailed", "run", "campaign", "analyze", "load_run", "load_campaign",
           "events", "TABLES", "executable"]


class Error(Exception):
    """The `mrtb` tool failed; the message is its one-line error."""

    def __init__(self, message, returncode=None, folder=None):
        super().__init__(message)
        self.returncode = returncode
        self.folder = folder


class ConfigError(Error):
    """Exit status 2: the config or an option was refused before anything ran."""


class TrialsFailed(Error):
    """Exit status 3: the folder was written, and some trials (runs) failed."""


def executable():
    """The `mrtb` tool: $MRTB_EXECUTABLE, else the one this package was built with, else `mrtb` on PATH."""
    env = os.environ.get("MRTB_EXECUTABLE")
    if env:
        return env
    try:
        from mrtb._build import MRTB_EXECUTABLE
        if os.access(MRTB_EXECUTABLE, os.X_OK):
            return MRTB_EXECUTABLE
    except ImportError:
        pass
    found = shutil.which("mrtb")
    if not found:
        raise Error("cannot find the mrtb tool (set MRTB_EXECUTABLE)")
    return found


def _yaml_text(value, indent=0):
    """`value` (dicts, lists, scalars) as YAML block text; strings are quoted as JSON strings are."""
    import json
    pad = "  " * indent
    if isinstance(value, dict):
        if not value:
            return pad + "{}\n"
        out = ""
        for k, v in value.items():
            if isinstance(v, (dict, list)) and v:
                out += f"{pad}{json.dumps(str(k))}:\n" + _yaml_text(v, indent + 1)
            else:
                out += f"{pad}{json.dumps(str(k))}: {_yaml_text(v).strip()}\n"
        return out
    if isinstance(value, list):
        if not value:
            return pad + "[]\n"
        return "".join(f"{pad}- {_yaml_text(v, indent + 1).strip()}\n" if not isinstance(v, (dict, list)) or not v
                       else f"{pad}-\n" + _yaml_text(v, indent + 1) for v in value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, (int, float)):
        return repr(value)
    return json.dumps(str(value))


def _call(args, config, base_dir):
    """Runs `mrtb ARGS CONFIG-FILE ...`; returns the output folder the tool reported."""
    tmp = None
    if isinstance(config, dict):
        # Relative paths in the dict are relative to base_dir, as a config file's are to its folder.
        fd, tmp = tempfile.mkstemp(prefix=".mrtb-config-", suffix=".yaml", dir=base_dir or os.getcwd())
        with os.fdopen(fd, "w") as f:
            f.write(_yaml_text(config))
        config = tmp
    elif not isinstance(config, (str, os.PathLike)):
        raise TypeError(f"config must be a YAML file's path or a dict, not {type(config).__name__}")
    try:
        p = subprocess.run([executable(), args[0], os.fspath(config)] + args[1:], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    finally:
        if tmp:
            os.unlink(tmp)
    folder = _reported_folder(p.stdout + p.stderr)
    if p.returncode == 0:
        return folder
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()] or [ln for ln in p.stdout.splitlines() if ln.strip()]
    message = lines[-1] if lines else f"mrtb {args[0]} exited with status {p.returncode}"
    if tmp:
        message = message.replace(tmp, "<config dict>")
    cls = {2: ConfigError, 3: TrialsFailed}.get(p.returncode, Error)
    raise cls(message, p.returncode, folder)


def _reported_folder(text):
    for line in reversed(text.splitlines()):
        if " -> " in line:
            return line.rsplit(" -> ", 1)[1].strip()
    return None


def _options(transport=None, out=None, extra=()):
    args = []
    if transport:
        args += ["--transport", transport]
    if out:
        args += ["--out", os.fspath(out)]
    return args + [str(a) for a in extra]


def run(config, *, transport=None, out=None, num_trials=None, base_dir=None, args=()):
    """`mrtb run`: config is a YAML file's path or a dict; returns the run folder."""
    extra = list(args) + (["--num-trials", num_trials] if num_trials is not None else [])
    return _call(["run"] + _options(transport, out, extra) + ["--quiet"], config, base_dir)


def campaign(config, *, transport=None, out=None, jobs=None, base_dir=None, args=()):
    """`mrtb campaign`: config is a campaign file's path or a dict; returns the campaign folder."""
    extra = list(args) + (["--jobs", jobs] if jobs is not None else [])
    return _call(["campaign"] + _options(transport, out, extra) + ["--progress", "none"], config, base_dir)


def analyze(folder, *, out=None, args=()):
    """`mrtb analyze FOLDER`: returns {name: DataFrame} of the analysis tables (q_values, references, ...)."""
    out = os.fspath(out) if out else os.path.join(os.fspath(folder), "analysis")
    p = subprocess.run([executable(), "analyze", os.fspath(folder), "--out", out, "--quiet"] + [str(a) for a in args],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    if p.returncode != 0:
        lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
        cls = ConfigError if p.returncode == 2 else Error
        raise cls(lines[-1] if lines else f"mrtb analyze exited with status {p.returncode}", p.returncode)
    return read_folder(out)
