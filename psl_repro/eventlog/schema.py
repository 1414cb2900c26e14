"""DuckDB schema of the event log (README.md describes the tables). Tables are append-only."""

from __future__ import annotations

from psl_repro.outcomes import Outcome

#: Bumped when a table changes incompatibly; a log of another version is refused. The meta key
#: step_seconds and the outcome CHECKs came later without a bump: no column changed, and the
#: rows of an older log pass the checks (eventlog.step_seconds reads such a log too).
SCHEMA_VERSION = 3  # 2: imagined places (trial_events.source_*, place_*; trials.place_*); 3: λ modes, recognition

#: The words an outcome column may hold (NULL too: no judgement, e.g. sensory_outcome of a goal-free trial).
_OUTCOME_WORDS = ", ".join(f"'{o}'" for o in Outcome)

TABLES: dict[str, str] = {
    # schema_version and step_seconds (the control step, psl_repro/outcomes.py) from the
    # log's creation on; a run adds run_id, config_json and started_at
    "meta": """
        key VARCHAR PRIMARY KEY,
        value VARCHAR
    """,
    # One row, appended when the run completes (tables are append-only); while a run is in
    # progress its identity and configuration are in meta and its progress in run_phases.
    "runs": """
        run_id VARCHAR PRIMARY KEY,
        started_at TIMESTAMP,
        finished_at TIMESTAMP,
        profile VARCHAR,
        seed BIGINT,
        config_json VARCHAR,
        code_version VARCHAR
    """,
    "run_phases": """
        run_id VARCHAR,
        phase VARCHAR,
        event VARCHAR,
        logged_at TIMESTAMP,
        seconds DOUBLE
    """,
    # The floor plan's TOML source, so figures can redraw the map from the log alone.
    "maps": """
        map_id VARCHAR PRIMARY KEY,
        name VARCHAR,
        source VARCHAR
    """,
    "demos": """
        demo_id INTEGER PRIMARY KEY,
        behavior VARCHAR,
        context VARCHAR,
        seed BIGINT,
        n_steps INTEGER,
        duration_s DOUBLE,
        verified BOOLEAN,
        map_id VARCHAR,
        origin VARCHAR
    """,
    "demo_events": """
        demo_id INTEGER,
        step INTEGER,
        t DOUBLE,
        x DOUBLE,
        y DOUBLE,
        theta DOUBLE,
        u_lin DOUBLE,
        u_ang DOUBLE,
        laser FLOAT[20]
    """,
    # The paper's demonstration check (Section 5; psl_repro/verification.py): PSL trained on
    # one behaviour's demonstrations alone drives that behaviour's own condition ``runs`` times.
    "demo_verifications": """
        run_id VARCHAR,
        behavior VARCHAR,
        runs INTEGER,
        correct INTEGER,
        fallback_share DOUBLE,
        collisions INTEGER,
        passed BOOLEAN,
        epochs INTEGER,
        seconds DOUBLE
    """,
    "models": """
        model_id VARCHAR PRIMARY KEY,
        run_id VARCHAR,
        n_hypotheses INTEGER,
        epochs INTEGER,
        train_seconds DOUBLE,
        params_json VARCHAR,
        n_roots INTEGER,
        summary_json VARCHAR,
        model_file VARCHAR,
        train_seed BIGINT
    """,
    "training_epochs": """
        model_id VARCHAR,
        epoch INTEGER,
        n_hypotheses INTEGER,
        correct_fraction DOUBLE,
        seconds DOUBLE
    """,
    "trials": f"""
        trial_id INTEGER PRIMARY KEY,
        run_id VARCHAR,
        model_id VARCHAR,
        condition VARCHAR,
        start_area VARCHAR,
        goal_area VARCHAR,
        context VARCHAR,
        mode VARCHAR,
        repetition INTEGER,
        seed BIGINT,
        outcome VARCHAR CHECK (outcome IN ({_OUTCOME_WORDS})),
        reached_goal VARCHAR,
        goal_time_s DOUBLE,
        n_steps INTEGER,
        end_reason VARCHAR,
        wall_seconds DOUBLE,
        sensory_goal VARCHAR,
        sensory_outcome VARCHAR CHECK (sensory_outcome IN ({_OUTCOME_WORDS})),
        sensory_time_s DOUBLE,  -- where the sensory goal's dwell began
        place_goal VARCHAR,  -- the first goal circle the imagined-place track enters
        place_outcome VARCHAR CHECK (place_outcome IN ({_OUTCOME_WORDS})),
        place_time_s DOUBLE,
        start_x DOUBLE,
        start_y DOUBLE,
        start_theta DOUBLE,
        n_collisions INTEGER,
        fallback_steps INTEGER,
        lambda_mode VARCHAR  -- goal, all or recognition (docs/recognition.md); NULL goal_area/context without a goal
    """,
    "trial_events": """
        trial_id INTEGER,
        step INTEGER,
        t DOUBLE,
        u_lin DOUBLE,
        u_ang DOUBLE,
        laser FLOAT[20],
        x DOUBLE,
        y DOUBLE,
        theta DOUBLE,
        n_matching INTEGER,
        fallback BOOLEAN,
        collided BOOLEAN,
        hypothesis_id INTEGER,
        hypothesis_length INTEGER,
        -- provenance of the drawn hypothesis's target: the demonstration step whose recorded
        -- event it is, and the pose there (the imagined place of step + 1); NULL when none drove
        source_demo_id INTEGER,
        source_step INTEGER,
        place_x DOUBLE,
        place_y DOUBLE
    """,
    "context_signals": """
        trial_id INTEGER,
        step INTEGER,
        context VARCHAR,
        "lambda" DOUBLE,  -- a keyword in DuckDB: quote it in queries
        delta DOUBLE,
        gamma DOUBLE
    """,
    # recognize (psl_repro/recognition.py, docs/recognition.md): one row per invocation
    "recognitions": """
        recognition_id VARCHAR PRIMARY KEY,
        created_at TIMESTAMP,
        learner VARCHAR,
        holdout VARCHAR,
        epochs INTEGER,  -- NULL for knn (it has no epochs)
        seed BIGINT,
        sigmas_json VARCHAR,
        best_sigma DOUBLE,  -- highest held-out final accuracy, then earliest median recognition
        n_holdout INTEGER,
        n_novel INTEGER,
        train_seconds DOUBLE,
        seconds DOUBLE,
        config_json VARCHAR
    """,
    # stream x sigma: a held-out demonstration (kind holdout), an overt trial of a novel condition (novel_overt)
    # or the teleoperator's drive along a novel route (novel_teleop; condition: the route's name). No new
    # column, so SCHEMA_VERSION stays.
    "recognition_streams": """
        recognition_id VARCHAR,
        stream_id INTEGER,
        kind VARCHAR,
        demo_id INTEGER,
        trial_id INTEGER,
        condition VARCHAR,
        truth VARCHAR,  -- the true behaviour's context (novel_overt: the goal's context that drove the run)
        sigma DOUBLE,
        n_steps INTEGER,
        duration_s DOUBLE,
        final_guess VARCHAR,  -- context of the largest gamma at the last step; NULL: a tie
        final_correct BOOLEAN,
        fraction_right DOUBLE,
        recognition_step INTEGER,  -- first step from which the largest gamma stays right; NULL: never
        recognition_s DOUBLE,
        recognition_fraction DOUBLE
    """,
    # held-out stream x sigma x step x context
    "recognition_signals": """
        recognition_id VARCHAR,
        stream_id INTEGER,
        sigma DOUBLE,
        step INTEGER,
        context VARCHAR,
        delta DOUBLE,
        gamma DOUBLE
    """,
}
