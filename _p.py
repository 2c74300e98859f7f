import sys,time
sys.path.insert(0,'tests/planner')
import numpy as np
from synthetic_hair import *
from services.planner.structure_tensor import *
from services.planner.path_integrator import *
import cProfile, pstats
s=draw_hair(wavy_field())
mask=np.zeros(s.grey.shape,bool); mask[20:460, 20:620]=True
gt=OrientationField(theta=s.theta.astype(np.float32), coherence=np.ones_like(s.theta,np.float32))
fl=FlowField.from_orientation(gt, mask)
pr=PathParams(integrator='rk4')
for integ in INTEGRATORS:
    pr=PathParams(integrator=integ)
    t0=time.perf_counter()
    for _ in range(50): r=trace_path(fl,(300,30),pr)
    print(integ, (time.perf_counter()-t0)/50*1e3, len(r.points))
t0=time.perf_counter()
for _ in range(50): sm=np.ascontiguousarray(mask, np.uint8)
print('mask conv', (time.perf_counter()-t0)/50*1e3)
cProfile.run('for _ in range(20): trace_path(fl,(300,30),pr)', '/tmp/prof')
pstats.Stats('/tmp/prof').sort_stats('tottime').print_stats(8)
