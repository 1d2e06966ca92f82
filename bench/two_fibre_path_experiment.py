import time, sys, numpy as np
from micro.two_fibre import TwoFibreModel, TwoFibreSetup
from micro.two_fibre_transient import TwoFibreTransient
np.set_printoptions(linewidth=200, precision=5)
rates = np.array([10, 1000])
x0 = float(sys.argv[1])
q = TwoFibreModel().run(rates, show_progress=False)
for n in [int(a) for a in sys.argv[2:]]:
    t = time.time()
    tr = TwoFibreTransient(TwoFibreSetup(start_offset=x0), n_steps=n)
    r = tr.run(rates, show_progress=False)
    tr.close()
    print(x0, n, "wall %.1f" % (time.time()-t), "ratio", r.F_x/q.F_x, "Fy/Fx", r.F_y_FM/r.F_x_FM, "misses", r.mesh["semi_lagrangian_misses"])
