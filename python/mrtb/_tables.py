"""The tables of a run or campaign folder as pandas DataFrames."""
import os

TABLES = ("trial_summary", "system_performance", "robot_performance", "target_performance", "link_performance",
          "drop_trace")


def _read_csv(path):
    import pandas as pd
    # keep_default_na=False: an empty `error` field is "", and "NA" in a table is text, as the tool wrote it.
    return pd.read_csv(path, keep_default_na=False, na_values=[])


def read_folder(folder):
    """{name: DataFrame} of every CSV file directly in `folder`."""
    folder = os.fspath(folder)
    if not os.path.isdir(folder):
        from mrtb import Error
        raise Error(f"{folder}: no such folder")
    return {f[:-4]: _read_csv(os.path.join(folder, f)) for f in sorted(os.listdir(folder)) if f.endswith(".csv")}


def _load(folder, what):
    folder = os.fspath(folder)
    from mrtb import Error
    if not os.path.isfile(os.path.join(folder, "trial_summary.csv")):
        raise Error(f"{folder}: not a {what} folder (no trial_summary.csv)")
    return {t: _read_csv(os.path.join(folder, t + ".csv")) for t in TABLES
            if os.path.isfile(os.path.join(folder, t + ".csv"))}


def load_run(folder):
    """{table: DataFrame} of an `mrtb run` folder (trial_summary, system_performance, ...)."""
    return _load(folder, "run")


def load_campaign(folder):
    """{table: DataFrame} of a campaign folder (the same tables, one row set per run)."""
    return _load(folder, "campaign")
