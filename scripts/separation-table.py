"""The cost of a separation: makespan with separation_epochs k = 0, 1, 2, 4 on the paper maps
(2, 4 and 8 UAVs, default starts) and on two random 24 x 26 fields whose swarm starts on one
pad at the west edge (8 and 16 UAVs), seed 7, default revisit settings.

Usage: python3 scripts/separation-table.py [GASWARM_BIN]; prints a Markdown table.
"""
import json, subprocess, random, sys, tempfile
from collections import deque
BIN=sys.argv[1] if len(sys.argv) > 1 else "target/release/gaswarm"
def field(seed, uavs, h=24, w=26):
    rng = random.Random(seed)
    free = [[rng.random() > 0.2 for _ in range(w)] for _ in range(h)]
    free[h//2][0] = True
    seen, q, order = {(h//2,0)}, deque([(h//2,0)]), []
    while q:
        r,c = q.popleft(); order.append((r,c))
        for nr,nc in ((r-1,c),(r+1,c),(r,c-1),(r,c+1)):
            if 0<=nr<h and 0<=nc<w and free[nr][nc] and (nr,nc) not in seen:
                seen.add((nr,nc)); q.append((nr,nc))
    path=f"{tempfile.gettempdir()}/separation-field-{seed}.txt"
    open(path,"w").write("\n".join("".join("." if (r,c) in seen else "#" for c in range(w)) for r in range(h))+"\n")
    starts=[]
    for r,c in order[:uavs]: starts += ["--start", f"{r},{c}"]
    return path, starts
cases=[(f"map{m}", f"maps/map{m}.txt", u, []) for m in range(1,7) for u in (2,4,8)]
for seed,u in ((8,8),(16,16)):
    p,s=field(seed,u); cases.append((f"pad-field-{seed}", p, u, s))
print("| case | UAVs | bound | k=0 | k=1 | k=2 | k=4 |")
print("|---|---|---|---|---|---|---|")
for name,path,u,starts in cases:
    row=[]; bound=None
    for k in (0,1,2,4):
        out=subprocess.run([BIN,"plan",path,"--uavs",str(u),"--seed","7","--separation-epochs",str(k)]+starts,capture_output=True,text=True)
        if out.returncode: row.append("err"); continue
        p=json.loads(out.stdout); bound=p["lower_bound"]
        row.append(f"{p['epochs']}{'' if p['covered'] else ' (not covered)'}")
    print(f"| {name} | {u} | {bound} | "+" | ".join(row)+" |", flush=True)
