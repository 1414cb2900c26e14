-- One row per trial with what the analysis derives from it: whether a goal was reached by the
-- path (reached), by the imagined place (place_reached) and by the sensory classifier, and
-- whether the path and sensory judgements agree (two runs that reach no goal by either agree).
-- The step is the log's (meta step_seconds); a log from before meta held it ran at {STEP_SECONDS}.
SELECT trial_id, run_id, model_id, condition, start_area, goal_area, context, mode, repetition, seed,
       outcome, reached_goal, goal_time_s, n_steps,
       n_steps * coalesce((SELECT CAST(value AS DOUBLE) FROM meta WHERE key = 'step_seconds'), {STEP_SECONDS})
           AS duration_s,
       end_reason,
       sensory_goal, sensory_outcome, sensory_time_s, place_goal, place_outcome, place_time_s,
       n_collisions, fallback_steps, wall_seconds,
       place_goal IS NOT NULL AS place_reached,
       reached_goal IS NOT NULL AS reached,
       sensory_goal IS NOT NULL AS sensory_reached,
       reached_goal IS NOT DISTINCT FROM sensory_goal AS classifiers_agree
FROM trials
ORDER BY trial_id
