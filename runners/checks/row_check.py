"""Re-run a sample of the committed result rows at this revision and compare the metrics.

    python -m runners.checks.row_check [N per table]

A change that must not change experiments 1 and 2 (the multi-lane road model, the sensor
model on every vehicle) is checked this way: it prints SAME or the differing metrics per
row, and "k/n rows identical".
"""
import math
import sys

import pandas as pd

from runners.sweeps.episodes import run_episode
KEYS=["scenario","planner","alpha","epsilon","sensor_range_m","seed","speed_noise_mps","ego_start_offset_m"]
METRICS=["crashed","v_mean_mps","max_abs_jerk_mps3","min_gap_m","min_time_headway_s","headway_at_merge_s","decisions","end_reason","final_gap_m"]
def pick(path, n, q=None):
    df=pd.read_csv(path)
    if q: df=df.query(q)
    return df.sample(n, random_state=1) if len(df)>n else df
n_rows = int(sys.argv[1]) if len(sys.argv) > 1 else 6
bad=0; total=0
for path,n,q in [("results/exp1_episodes.csv",n_rows,None),("results/exp2_episodes.csv",n_rows,None)]:
    for _,row in pick(path,n,q).iterrows():
        cfg={k:row[k] for k in KEYS if k in row and not (isinstance(row[k],float) and math.isnan(row[k]))}
        for k in ("seed",): cfg[k]=int(cfg[k])
        got=run_episode(cfg)
        diffs=[]
        for m in METRICS:
            a=row.get(m); b=got.get(m)
            fa=isinstance(a,float) and math.isnan(a); fb=b is None or (isinstance(b,float) and math.isnan(b))
            if fa and fb: continue
            try:
                if abs(float(a)-float(b))>1e-6: diffs.append((m,a,b))
            except (TypeError,ValueError):
                if str(a)!=str(b): diffs.append((m,a,b))
        total+=1; bad+=bool(diffs)
        print(cfg["planner"], cfg.get("sensor_range_m"), cfg["seed"], "SAME" if not diffs else diffs, flush=True)
print(f"{total-bad}/{total} rows identical")
