"""Analysis of a psl_repro log: SQL views (the ``.sql`` files beside this module), pure
functions over DataFrames (:mod:`analysis.metrics`) and the paper's numbers
(:mod:`analysis.paper`). Everything reads only the DuckDB log.

The files name an outcome as ``'{CORRECT}'`` (a member of :class:`psl_repro.outcomes.Outcome`,
filled in by :func:`view_sql`) and read the control step from the log's ``meta``
(``step_seconds``). ``install_views(con)`` creates the views in a log opened for writing (so users can query
them later), or as TEMP views on a read-only connection (old logs stay untouched).
"""

from __future__ import annotations

from importlib import resources

#: Views in dependency order; each is the SELECT in ``<name>.sql``.
VIEWS = ("trial_outcomes", "goal_rates", "goal_rates_overall", "execution_times", "classifier_agreement",
         "goal_context_signals", "top_context_signals", "matching_over_time", "model_facts")


def view_sql(name: str) -> str:
    """The SELECT of view ``name``, its outcome names filled in with their words (and the
    control step for a log whose meta lacks it, as eventlog.step_seconds)."""
    from psl_repro.outcomes import STEP_SECONDS, Outcome

    text = resources.files("analysis").joinpath(f"{name}.sql").read_text(encoding="utf-8")
    return text.format_map({"STEP_SECONDS": repr(STEP_SECONDS), **{o.name: o.value for o in Outcome}})


def _read_only(con) -> bool:
    import duckdb  # here, not at the top: a process that only draws figures never loads duckdb

    try:
        return con.execute("SELECT current_setting('access_mode')").fetchall()[0][0] == "read_only"
    except duckdb.Error:
        return False


def install_views(con, temp: bool | None = None) -> str:
    """Create (or replace) every analysis view; returns 'persistent' or 'temp'."""
    import duckdb

    temp = _read_only(con) if temp is None else temp
    kind = "TEMP VIEW" if temp else "VIEW"
    for name in VIEWS:
        body = view_sql(name).strip().rstrip(";")
        try:
            con.execute(f"CREATE OR REPLACE {kind} {name} AS\n{body}")
        except duckdb.InvalidInputException:
            if temp:
                raise
            return install_views(con, temp=True)  # attached read-only after all
    return "temp" if temp else "persistent"


def ensure_views(con) -> None:
    """Install the views unless every one is already there (persistent or temp)."""
    have = {r[0] for r in con.execute("SELECT view_name FROM duckdb_views()").fetchall()}
    if not set(VIEWS) <= have:
        install_views(con)
