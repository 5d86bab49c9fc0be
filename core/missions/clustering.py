"""Group imported sensors into K clusters: k-means, and a balanced variant with equal cluster sizes.

Both are written here in numpy (Lloyd's algorithm with k-means++ seeding) rather than taken from
scikit-learn: the importer needs a few dozen lines of it, not a new dependency. Randomness comes only from
the ``np.random.Generator`` passed in, so a seed gives the same clusters on every machine.
"""

from __future__ import annotations

import numpy as np


def _squared_distances(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(N, K) squared Euclidean distances."""
    return ((points[:, None, :] - centres[None, :, :]) ** 2).sum(axis=-1)


def kmeans_plus_plus(points: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """(K, 2) initial centres by k-means++: each next centre drawn with probability ~ D(x)^2.

    When every remaining point coincides with a centre (D = 0 everywhere), the next one is drawn uniformly.
    """
    n = len(points)
    centres = np.empty((k, points.shape[1]))
    centres[0] = points[rng.integers(n)]
    d2 = _squared_distances(points, centres[:1])[:, 0]
    for j in range(1, k):
        total = float(d2.sum())
        idx = int(rng.choice(n, p=d2 / total)) if total > 0 and np.isfinite(total) else int(rng.integers(n))
        centres[j] = points[idx]
        d2 = np.minimum(d2, ((points - centres[j]) ** 2).sum(axis=1))
    return centres


def _fill_empty(labels: np.ndarray, d2: np.ndarray, k: int) -> None:
    """Give every empty cluster a point, in place: the farthest from its centre among clusters of > 1."""
    while True:
        sizes = np.bincount(labels, minlength=k)
        empty = np.flatnonzero(sizes == 0)
        if not len(empty):
            return
        own = d2[np.arange(len(labels)), labels]
        own = np.where(sizes[labels] > 1, own, -1.0)
        labels[int(np.argmax(own))] = int(empty[0])


def _means(points: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    sizes = np.bincount(labels, minlength=k).astype(float)
    out = np.empty((k, points.shape[1]))
    for dim in range(points.shape[1]):
        out[:, dim] = np.bincount(labels, weights=points[:, dim], minlength=k) / sizes
    return out


def _inertia(points: np.ndarray, labels: np.ndarray, centres: np.ndarray) -> float:
    return float(((points - centres[labels]) ** 2).sum())


def kmeans(
    points: np.ndarray, k: int, rng: np.random.Generator, *, n_init: int = 4, max_iter: int = 300
) -> np.ndarray:
    """(N,) labels 0..K-1 of Lloyd's k-means, the best (least inertia) of ``n_init`` k-means++ starts.

    Args:
        points: (N, 2) coordinates, N >= K.
        k: number of clusters, >= 1.
        rng: the only source of randomness.

    Every cluster is non-empty: a cluster left empty by an assignment step takes the point farthest from its
    own centre (among clusters with more than one point).
    """
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    if not 1 <= k <= n:
        raise ValueError(f"k must lie in 1..{n} (the number of points), got {k}")
    pts = pts - pts.mean(axis=0)  # better conditioned squared distances for far-away frames
    best_labels, best_inertia = None, np.inf
    for _ in range(n_init):
        centres = kmeans_plus_plus(pts, k, rng)
        labels = None
        for _ in range(max_iter):
            d2 = _squared_distances(pts, centres)
            new = np.argmin(d2, axis=1)
            _fill_empty(new, d2, k)
            if labels is not None and np.array_equal(new, labels):
                break
            labels = new
            centres = _means(pts, labels, k)
        inertia = _inertia(pts, labels, centres)
        if inertia < best_inertia:
            best_labels, best_inertia = labels, inertia
    return best_labels


def capacitated_assignment(distances: np.ndarray) -> np.ndarray:
    """(N,) labels with every cluster holding floor(N/K) or ceil(N/K) points (exactly N mod K hold the ceil).

    Greedy by regret: points are taken in decreasing order of (distance to their second-nearest centre minus
    distance to the nearest), i.e. those that would lose most by not getting their favourite go first; each
    goes to the nearest centre that still has room. ``distances``: (N, K).
    """
    n, k = distances.shape
    small, extra = divmod(n, k)  # ``extra`` clusters may grow to small + 1
    ranked = np.argsort(distances, axis=1, kind="stable")
    if k > 1:
        two = np.take_along_axis(distances, ranked[:, :2], axis=1)
        regret = two[:, 1] - two[:, 0]
    else:
        regret = np.zeros(n)
    labels = np.empty(n, dtype=np.int64)
    counts = np.zeros(k, dtype=np.int64)
    for i in np.argsort(-regret, kind="stable"):
        for c in ranked[i]:
            if counts[c] < small or (counts[c] == small and extra > 0):
                if counts[c] == small:
                    extra -= 1
                counts[c] += 1
                labels[i] = c
                break
    return labels


def balanced_kmeans(
    points: np.ndarray, k: int, rng: np.random.Generator, *, max_iter: int = 50
) -> np.ndarray:
    """(N,) labels of K clusters whose sizes differ by at most one.

    Rule: start from ``kmeans``' centres; repeat { assign the points by ``capacitated_assignment`` (floor or
    ceil of N/K per cluster, greedy by distance regret); move each centre to its points' mean } until the
    assignment stops changing or ``max_iter`` rounds; return the assignment of least inertia seen. A heuristic
    (the exact problem is a min-cost flow), good enough to even out the data each sink relays.
    """
    pts = np.asarray(points, dtype=float)
    pts = pts - pts.mean(axis=0)
    labels = kmeans(pts, k, rng)
    centres = _means(pts, labels, k)
    best_labels, best_inertia, previous = None, np.inf, None
    for _ in range(max_iter):
        labels = capacitated_assignment(np.sqrt(_squared_distances(pts, centres)))
        if previous is not None and np.array_equal(labels, previous):
            break
        previous = labels
        centres = _means(pts, labels, k)
        inertia = _inertia(pts, labels, centres)
        if inertia < best_inertia:
            best_labels, best_inertia = labels, inertia
    return best_labels
