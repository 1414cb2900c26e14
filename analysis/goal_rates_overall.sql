-- Goal-reach frequencies per mode over all conditions (Section 7: the paper's overt
-- 65 / 29 / 6 % and covert 75 / 7 / 18 % correct / other goal / failed).
SELECT mode, count(*) AS runs,
       avg(CASE WHEN outcome = '{CORRECT}' THEN 1.0 ELSE 0.0 END) AS correct,
       avg(CASE WHEN outcome = '{WRONG_GOAL}' THEN 1.0 ELSE 0.0 END) AS wrong_goal,
       avg(CASE WHEN outcome = '{FAILED}' THEN 1.0 ELSE 0.0 END) AS failed,
       avg(CASE WHEN sensory_outcome = '{CORRECT}' THEN 1.0 ELSE 0.0 END) AS sensory_correct,
       avg(CASE WHEN sensory_outcome = '{WRONG_GOAL}' THEN 1.0 ELSE 0.0 END) AS sensory_wrong_goal,
       avg(CASE WHEN sensory_outcome = '{FAILED}' THEN 1.0 ELSE 0.0 END) AS sensory_failed,
       avg(CASE WHEN place_outcome = '{CORRECT}' THEN 1.0 ELSE 0.0 END) AS place_correct,
       avg(CASE WHEN place_outcome = '{WRONG_GOAL}' THEN 1.0 ELSE 0.0 END) AS place_wrong_goal,
       avg(CASE WHEN place_outcome = '{FAILED}' THEN 1.0 ELSE 0.0 END) AS place_failed
FROM trial_outcomes
GROUP BY mode
ORDER BY CASE mode WHEN 'overt' THEN 0 WHEN 'covert' THEN 1 ELSE 2 END, mode
