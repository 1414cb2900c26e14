-- Goal-reach frequencies per condition and mode (Figure 7). Fractions of runs; the bootstrap
-- intervals are computed in Python (analysis.metrics.goal_rates).
SELECT condition, mode, count(*) AS runs,
       avg(CASE WHEN outcome = '{CORRECT}' THEN 1.0 ELSE 0.0 END) AS correct,
       avg(CASE WHEN outcome = '{WRONG_GOAL}' THEN 1.0 ELSE 0.0 END) AS wrong_goal,
       avg(CASE WHEN outcome = '{FAILED}' THEN 1.0 ELSE 0.0 END) AS failed,
       avg(CASE WHEN sensory_outcome = '{CORRECT}' THEN 1.0 ELSE 0.0 END) AS sensory_correct,
       avg(CASE WHEN place_outcome = '{CORRECT}' THEN 1.0 ELSE 0.0 END) AS place_correct,
       min(trial_id) AS first_trial
FROM trial_outcomes
GROUP BY condition, mode
ORDER BY first_trial
