"""scikit-learn's GaussianMixture from given initial parameters, for the check of TAPAS-GMM's
EM (trainer/tests/tapas_gmm.rs): reads the data and the initial weights, means and precisions
as JSON, runs exactly `iterations` EM iterations and prints the weights, means and
covariances as JSON."""
import json
import sys
import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture

d = json.load(open(sys.argv[1]))
x = np.array(d["x"], dtype=float)
gm = GaussianMixture(
    n_components=len(d["weights"]),
    covariance_type="full",
    tol=0.0,  # never stop early: exactly max_iter iterations
    reg_covar=d["reg_covar"],
    max_iter=d["iterations"],
    n_init=1,
    weights_init=np.array(d["weights"]),
    means_init=np.array(d["means"]),
    precisions_init=np.array(d["precisions"]),
)
with warnings.catch_warnings():
    warnings.simplefilter("ignore", ConvergenceWarning)
    gm.fit(x)
assert gm.n_iter_ == d["iterations"], gm.n_iter_
json.dump(
    {
        "weights": gm.weights_.tolist(),
        "means": gm.means_.tolist(),
        "covariances": gm.covariances_.tolist(),
    },
    sys.stdout,
)
