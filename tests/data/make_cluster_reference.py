#!/usr/bin/python3
"""Reference outputs of scikit-learn's DBSCAN and silhouette_score for tests/test_cluster.cpp.

Run with Debian's Python and python3-sklearn (1.2), not a virtualenv:
    /usr/bin/python3 tests/data/make_cluster_reference.py > tests/data/cluster_reference.json

Datasets are seeded; coordinates are rounded to 1 µm (6 decimals), so that the JSON text is the
exact double the C++ test reads. No pair of points is allowed within 1e-9 m of a tested eps, so
that the neighbour relation cannot depend on rounding in either implementation.
"""
import json
import sys

import numpy as np
import sklearn
from sklearn.cluster import DBSCAN
from sklearn.datasets import make_blobs
from sklearn.metrics import silhouette_score
from scipy.spatial.distance import pdist


def rounded(x):
    return np.round(np.asarray(x, dtype=np.float64), 6)


def blobs_2d():
    rng = np.random.default_rng(5)
    x, truth = make_blobs(n_samples=500, centers=[[0, 0], [3, 0], [0, 3], [3.2, 3.1]],
                          cluster_std=[0.4, 0.5, 0.3, 0.6], random_state=5)
    noise = rng.uniform(-2, 5, size=(80, 2))
    x = np.vstack([x, noise])
    truth = np.concatenate([truth, np.full(80, -1)])
    order = rng.permutation(len(x))  # mixed, so that cluster numbering order is exercised
    return rounded(x[order]), truth[order]


def blobs_3d():
    rng = np.random.default_rng(6)
    x, truth = make_blobs(n_samples=700, n_features=3, centers=5, cluster_std=0.6,
                          center_box=(-6, 6), random_state=6)
    noise = rng.uniform(-8, 8, size=(100, 3))
    x = np.vstack([x, noise])
    truth = np.concatenate([truth, np.full(100, -1)])
    order = rng.permutation(len(x))
    return rounded(x[order]), truth[order]


def rut_pair():
    """Two wheel-path ruts as rut candidates: points 4–29 mm below a lane, 1.2 m along x, each rut
    0.2 m wide at y = ±0.45 m (about 2500 points/m², 20 mm spacing); plus scattered candidates
    (texture, noise) over the lane."""
    rng = np.random.default_rng(7)
    parts, truth = [], []
    for k, yc in enumerate((-0.45, 0.45)):
        m = 600
        xs = rng.uniform(0, 1.2, m)
        ys = yc + rng.uniform(-0.1, 0.1, m)
        depth = 0.025 * np.cos(np.pi * (ys - yc) / 0.2) ** 2 + 0.004
        zs = -depth + rng.normal(0, 0.001, m)
        parts.append(np.column_stack([xs, ys, zs]))
        truth.append(np.full(m, k))
    noise = np.column_stack([rng.uniform(0, 1.2, 120), rng.uniform(-0.7, 0.7, 120), rng.uniform(-0.03, 0, 120)])
    parts.append(noise)
    truth.append(np.full(120, -1))
    x, truth = np.vstack(parts), np.concatenate(truth)
    order = rng.permutation(len(x))
    return rounded(x[order]), truth[order]


def check_no_ties(x, eps):
    d = pdist(x)
    gap = np.min(np.abs(d - eps))
    assert gap > 1e-9, f"a pair of points lies {gap} from eps {eps}"


def dbscan_case(x, eps, min_samples):
    check_no_ties(x, eps)
    db = DBSCAN(eps=eps, min_samples=min_samples).fit(x)
    return {
        "eps": eps,
        "min_samples": min_samples,
        "labels": db.labels_.tolist(),
        "core_sample_indices": db.core_sample_indices_.tolist(),
    }


def silhouette_score_without_noise(x, labels):
    mask = labels >= 0
    return float(silhouette_score(x[mask], labels[mask]))


def main():
    out = {"sklearn": sklearn.__version__, "datasets": []}
    rut, rut_truth = rut_pair()
    specs = [
        ("blobs_2d", *blobs_2d(), [(0.3, 5), (0.5, 10), (0.2, 3), (0.8, 25)]),
        ("blobs_3d", *blobs_3d(), [(0.6, 5), (1.0, 12), (0.45, 4)]),
        ("rut_pair", rut, rut_truth, [(0.04, 8), (0.05, 10), (0.03, 4)]),
        # The same ruts clustered on x, y only (the footprint on a height map).
        ("rut_pair_xy", rut[:, :2], rut_truth, [(0.04, 8), (0.03, 5)]),
    ]
    for name, x, truth, params in specs:
        cases = [dbscan_case(x, eps, m) for eps, m in params]
        # Scores of the labellings below (noise left out), and of each DBSCAN case's labels.
        # "odd" has a cluster of one point (s = 0 there) and labels that are not consecutive.
        odd = np.where(truth >= 0, truth * 3 + 1, -1)
        odd[np.argmax(truth >= 0)] = 100
        labellings = {"truth": truth.tolist(), "odd": odd.tolist()}
        silhouettes = [{"labels": k, "score": silhouette_score_without_noise(x, np.asarray(v))}
                       for k, v in labellings.items()]
        for i, c in enumerate(cases):
            labels = np.asarray(c["labels"])
            if len(set(labels[labels >= 0])) >= 2:
                silhouettes.append({"dbscan": i, "score": silhouette_score_without_noise(x, labels)})
        out["datasets"].append({
            "name": name,
            "points": x.tolist(),
            "dbscan": cases,
            "labellings": labellings,
            "silhouette": silhouettes,
        })
    json.dump(out, sys.stdout, separators=(",", ":"))
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
