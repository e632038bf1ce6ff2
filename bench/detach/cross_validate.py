# Offline check of part 3: how well does each detector tell, from the trajectory alone, the MST-Q
# trials that give a valid measurement from those that do not? 5-fold cross-validation on one
# study's acquisition. (a) the failure guard's rule: 1-NN in foot-path space (RMS over the x-z path);
# (b) a logistic classifier on the foot path (+ squares), P(valid) >= p.
# Usage: python3 cross_validate.py RUN  (a run folder of `ftfof run --profile mst-q`; pure Python)
import csv, json, math, os, random, sys
run = sys.argv[1]
rows = list(csv.DictReader(open(f'{run}/sample/trajectories.csv')))
from math import comb
def bz(c, t): return sum(comb(5, i) * t**i * (1 - t)**(5 - i) * c[i] for i in range(6))
X, P, Y, K = [], [], [], []
names = ['P3x','P4x','P5x','P10x','P11x','P12x','P3z','P4z','P5z','P10z','P11z','P12z']
for r in rows:
    d = f"{run}/data/sample-{int(r['id']):05d}/meta.json"
    if not os.path.exists(d): continue
    m = json.load(open(d))
    f = m['simulator']['flags']
    valid = not (f['no_complete_detachment'] or f['photo_switch_not_fired'] or f['foot_low_when_plate_arrived'])
    cp = [[float(r[f'P{k}{a}_m']) for a in 'xz'] for k in range(16)]
    path = []
    for seg in range(3):
        c = cp[5*seg:5*seg+6]
        for j in range(12):
            t = j / 12
            path.append((bz([p[0] for p in c], t), bz([p[1] for p in c], t)))
    X.append([float(r[n + '_m']) for n in names]); P.append(path); Y.append(valid); K.append('valid' if valid else ('low' if f['foot_low_when_plate_arrived'] and not (f['no_complete_detachment'] or f['photo_switch_not_fired']) else 'nodetach'))
n = len(Y); print(f'{n} trials, {sum(Y)} valid ({100*sum(Y)/n:.1f} %)')
free = [j for j in range(12) if max(x[j] for x in X) - min(x[j] for x in X) > 1e-12]
mu = [sum(x[j] for x in X)/n for j in range(12)]
sd = [max(1e-12, math.sqrt(sum((x[j]-mu[j])**2 for x in X)/n)) for j in range(12)]
# The classifier of ftfof-optimize/src/detach.rs: x and z at 36 path points, standardised, and
# their squares (here the 36 points are 12 per segment; the Rust one spreads 36 over the grid).
PX = [[c for p in path for c in p] for path in P]
m2 = len(PX[0])
mu2 = [sum(x[j] for x in PX)/n for j in range(m2)]
sd2 = [max(1e-9, math.sqrt(sum((x[j]-mu2[j])**2 for x in PX)/n)) for j in range(m2)]
def feats(x):
    z = [(x[j]-mu2[j])/sd2[j] for j in range(m2) if sd2[j] > 1e-6]
    return [1.0] + z + [v*v for v in z]
F = [feats(x) for x in PX]
idx = list(range(n)); random.Random(1).shuffle(idx)
folds = [idx[k::5] for k in range(5)]
def rms(a, b): return math.sqrt(sum((p[0]-q[0])**2 + (p[1]-q[1])**2 for p, q in zip(a, b)) / len(a))
def logistic(tr):
    w = [0.0]*len(F[0]); lr = 0.1
    for it in range(400):
        g = [0.0]*len(w)
        for i in tr:
            s = sum(wi*fi for wi, fi in zip(w, F[i])); p = 1/(1+math.exp(-max(-30, min(30, s))))
            e = p - (1.0 if Y[i] else 0.0)
            for k, fi in enumerate(F[i]): g[k] += e*fi
        w = [wi - lr*(gi/len(tr) + 1e-3*wi) for wi, gi in zip(w, g)]
    return w
res = {'1nn': [], **{f'logit p>={p}': [] for p in (0.5, 0.8, 0.9)}}
for k in range(5):
    te = folds[k]; tr = [i for j in range(5) if j != k for i in folds[j]]
    w = logistic(tr)
    for i in te:
        dv = min(rms(P[i], P[j]) for j in tr if Y[j]); df = min(rms(P[i], P[j]) for j in tr if not Y[j])
        res['1nn'].append((dv <= df, Y[i], K[i]))
        s = sum(wi*fi for wi, fi in zip(w, F[i])); p = 1/(1+math.exp(-max(-30, min(30, s))))
        for th in (0.5, 0.8, 0.9): res[f'logit p>={th}'].append((p >= th, Y[i], K[i]))
for name, v in res.items():
    for kind in ('low','nodetach'):
        tot=sum(1 for s,y,k in v if k==kind); c=sum(1 for s,y,k in v if k==kind and not s)
        print(f'   {name} {kind}: caught {c}/{tot}')
    v=[(s,y) for s,y,k in v]
    safe = [y for s, y in v if s]
    fail_safe = sum(1 for y in safe if not y)
    kept = sum(1 for s, y in v if s and y)
    print(f'{name:14s}: predicted safe {len(safe)}; of them failed {fail_safe} ({100*fail_safe/max(1,len(safe)):.1f} %); '
          f'valid kept {kept}/{sum(Y)} ({100*kept/sum(Y):.1f} %); failed caught {sum(1 for s,y in v if not s and not y)}/{n-sum(Y)}')
