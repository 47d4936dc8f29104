"""A trial's event log (events.csv, docs/observing.md) as one DataFrame, a row per record."""
import os

# The fields of each record kind after the kind letter; the last field of N and of E is the rest of the
# line. N (the channel and clock) is absent from a schema-1 log.
FIELDS = {
    "V": ("format", "version"),
    "T": ("trial_id", "seed", "grid_side", "robots", "clock", "allocator", "bundle_length", "channel_model"),
    "N": ("delay_kind", "delay_mean_s", "delay_jitter_s", "rate_bytes_per_s", "queue_limit", "scale", "loss"),
    "G": ("index", "x", "y"),
    "R": ("robot", "x", "y", "hx", "hy"),
    "W": ("t", "robot"),
    "S": ("t", "robot", "x", "y", "hx", "hy", "reason", "moved", "goal", "bundle", "path"),
    "P": ("t", "sender", "seq", "category", "bytes"),
    "M": ("t", "robot", "fx", "fy", "tx", "ty", "target", "first"),
    "C": ("t", "a", "b", "x", "y", "swap"),
    "E": ("t", "events", "status", "reason"),
}
FATE_DELIVERED = ("t", "sender", "seq", "receiver", "d")
FATE_DROPPED = ("t", "sender", "seq", "receiver", "x", "cause")
NUMERIC = {"t", "robot", "x", "y", "hx", "hy", "moved", "sender", "seq", "category", "bytes", "receiver", "fx",
           "fy", "tx", "ty", "target", "first", "a", "b", "swap", "events", "index", "trial_id", "seed",
           "grid_side", "robots", "bundle_length", "delay_mean_s", "delay_jitter_s", "rate_bytes_per_s",
           "queue_limit", "scale"}


def events(trial_folder):
    """The event log of a trial folder (or an events.csv path): columns `kind` and the union of the record
    kinds' fields (a field a kind lacks is empty); F records have `fate` delivered or dropped."""
    import pandas as pd
    from mrtb import Error
    path = os.fspath(trial_folder)
    if os.path.isdir(path):
        path = os.path.join(path, "events.csv")
    if not os.path.isfile(path):
        raise Error(f"{path}: no such event log (output.event_log keeps one per trial)")
    rows = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.rstrip("\n")
            kind = line[:1]
            if kind == "F":
                parts = line.split(",")
                names = FATE_DELIVERED if len(parts) == 6 else FATE_DROPPED
            elif kind in FIELDS:
                names = FIELDS[kind]
                parts = line.split(",", len(names))
            else:
                raise Error(f"{path}:{n}: unknown record '{line[:20]}'")
            if len(parts) != len(names) + 1:
                raise Error(f"{path}:{n}: a {kind} record has {len(parts) - 1} fields, not {len(names)}")
            row = dict(zip(names, parts[1:]))
            if kind == "F":
                row["fate"] = "delivered" if names is FATE_DELIVERED else "dropped"
            row["kind"] = kind
            rows.append(row)
    df = pd.DataFrame(rows)
    for c in df.columns:
        if c in NUMERIC:
            df[c] = pd.to_numeric(df[c], errors="coerce")
    return df[["kind"] + [c for c in df.columns if c != "kind"]]
