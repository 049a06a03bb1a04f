"""The LbD libraries a lab would use, as independent peers of the learner's Rust ports
(nodes/agree_hmm_learner/src/primitives): reads one JSON request on stdin, prints the library's
answer as JSON. Requests (angles in rad, arrays nested as [repetition][joint][sample]):
  {"method": "promp", "reps": ..., "weights": 30}            -> {"mean": [joint][sample]}
  {"method": "dmp", "y": [joint][sample], "dt": s, "weights": 30} -> {"y": [joint][sample]}
  {"method": "gmr", "x": [[phase, q...]...], "priors", "means", "covariances",
   "iterations": N, "at": [phase...]}                         -> {"y": [sample][joint]}
"""
import json
import sys

import numpy as np


def promp(req):
    from movement_primitives.promp import ProMP

    reps = np.array(req["reps"], dtype=float)  # (R, J, n)
    r, j, n = reps.shape
    ys = np.transpose(reps, (0, 2, 1)).copy()  # (R, n, J)
    ts = np.array([np.linspace(0.0, 1.0, n) for _ in range(r)])
    p = ProMP(n_dims=j, n_weights_per_dim=req["weights"])
    p.imitate(ts, ys)
    return {"mean": p.mean_trajectory(np.linspace(0.0, 1.0, n)).T.tolist()}


def dmp(req):
    from movement_primitives.dmp import DMP

    y = np.array(req["y"], dtype=float).T  # (n, J)
    n, j = y.shape
    dt = req["dt"]
    t = np.arange(n) * dt
    d = DMP(n_dims=j, execution_time=t[-1], dt=dt, n_weights_per_dim=req["weights"])
    d.imitate(t, y)
    _, out = d.open_loop()
    return {"y": out.T.tolist()}


def gmr(req):
    from gmr import GMM

    k = len(req["priors"])
    g = GMM(
        n_components=k,
        priors=np.array(req["priors"], dtype=float),
        means=np.array(req["means"], dtype=float),
        covariances=np.array(req["covariances"], dtype=float),
        random_state=0,
    )
    # From the given mixture, exactly `iterations` EM steps (no convergence test, no draws).
    g.from_samples(np.array(req["x"], dtype=float), R_diff=-np.inf, n_iter=req["iterations"])
    at = np.array(req["at"], dtype=float)[:, np.newaxis]
    return {"y": g.predict(np.array([0]), at).tolist()}


if __name__ == "__main__":
    request = json.load(sys.stdin)
    answer = {"promp": promp, "dmp": dmp, "gmr": gmr}[request["method"]](request)
    json.dump(answer, sys.stdout)
