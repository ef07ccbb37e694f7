"""``flight-diagrams replay``: real flight logs through the project's estimators, against the autopilot's own.

One job per module, in the order data flows:

* :mod:`~qualification.replay.flight_log` — the log model every reader produces (ENU/FLU, SI, log seconds);
* :mod:`~qualification.replay.ulog_reader` — PX4 ULog (pyulog), the only place that knows NED/FRD;
* :mod:`~qualification.replay.csv_reader` — the documented CSV schema for other autopilots;
* :mod:`~qualification.replay.frames` — the frame conversions and batch attitude arithmetic;
* :mod:`~qualification.replay.tuning` — the estimator configuration derived from the log;
* :mod:`~qualification.replay.feed` — the records, the clock, the fixed-lag GPS delay, per-fix outcomes;
* :mod:`~qualification.replay.compare` — alignment of the references and the pairwise differences;
* :mod:`~qualification.replay.outputs` — trajectory logs, JSON, plots, HTML (written whole or not at all);
* :mod:`~qualification.replay.progress` — the progress bar;
* :mod:`~qualification.replay.command` — the CLI subcommand.
"""
