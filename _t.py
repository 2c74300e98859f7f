import sys,time
sys.path.insert(0,'tests/planner')
import numpy as np, cv2
from synthetic_hair import *
from services.planner.shock_filter import *
from services.planner.structure_tensor import *
from services.planner.path_integrator import *
s=draw_hair(wavy_field())
of=find_orientations(shock_filter(s.grey))
mask=np.zeros(s.grey.shape,bool); mask[20:460, 20:620]=True
flow=FlowField.from_orientation(of, mask)
# GT flow
gt=OrientationField(theta=s.theta.astype(np.float32), coherence=np.ones_like(s.theta,np.float32))
gflow=FlowField.from_orientation(gt, mask)
rng=np.random.default_rng(1)
starts=rng.uniform([30,30],[610,200],(50,2))
def align(pts, theta):
    d=np.diff(pts,axis=0); mid=(pts[1:]+pts[:-1])/2
    t=theta[np.round(mid[:,1]).astype(int), np.round(mid[:,0]).astype(int)]
    u=d/np.linalg.norm(d,axis=1,keepdims=True)
    return np.abs(u[:,0]*np.cos(t)+u[:,1]*np.sin(t)).mean()
def straight(p): return np.linalg.norm(p[-1]-p[0])/np.sum(np.linalg.norm(np.diff(p,axis=0),axis=1))
for fl,name in [(gflow,'gt'),(flow,'est')]:
  for integ in INTEGRATORS:
    for st in [0,0.5,0.8,0.9]:
        pr=PathParams(integrator=integ, straightness=st)
        t0=time.perf_counter(); res=[trace_path(fl, tuple(p), pr) for p in starts]; dt=(time.perf_counter()-t0)/len(starts)*1e3
        al=np.mean([align(r.points, s.theta) for r in res if len(r.points)>2]); L=np.mean([len(r.points) for r in res])
        sr=np.mean([straight(r.points) for r in res if len(r.points)>2])
        from collections import Counter
        print(name, integ, st, 'ms %.3f'%dt, 'align %.4f'%al, 'straight %.3f'%sr, 'npts %.1f'%L, Counter(r.stop_reason.value for r in res))
