"""Fully automatic cross-associations (parameter-free MDL co-clustering of a binary matrix).

Lu et al. (Sec. 5.2.1, Algorithm 3) bicluster the binarised displacement matrix with the
cross-associations of Chakrabarti, Papadimitriou, Modha and Faloutsos (KDD 2004): rows and
columns are split into disjoint groups so that every rectangle (block) of the reordered matrix
is homogeneous, and the numbers of groups are chosen by the minimum description length (MDL)
principle, without any user parameter.

This module implements that method from its published description, with vectorised cost
updates, plus an optional spatial prior on the column groups (Lu et al., Sec. 6.2).

Notation (KDD 2004, Sec. 3): an ``m x n`` binary matrix D, ``k`` row groups of sizes ``a_i``,
``l`` column groups of sizes ``b_j``; block ``D_ij`` has ``n(D_ij) = a_i b_j`` cells of which
``n_1(D_ij)`` are ones, density ``P_ij = n_1 / n``. All costs are in bits.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.special import gammaln
from sklearn.base import BaseEstimator
from sklearn.utils import check_random_state

from intrashape.compare.spatial import _as_adjacency, greedy_colouring, split_into_components

__all__ = [
    "CostBreakdown",
    "CrossAssociations",
    "block_code_cost",
    "log_star",
    "total_cost",
]

_LOG2_C0 = float(np.log2(2.865064))  # Rissanen's universal code constant
_SPATIAL_CHOICES = (None, "potts", "components", "potts+components")


def log_star(n) -> float:
    """Universal code length of a positive integer, ``log* n`` (Rissanen 1983), in bits.

    ``log* n = log2(c0) + log2 n + log2 log2 n + ...`` summing the positive terms, with
    ``c0 = 2.865064``.

    Parameters
    ----------
    n : int >= 1

    Returns
    -------
    float
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"log* is defined for positive integers, got {n}")
    bits = _LOG2_C0
    x = np.log2(n)
    while x > 0:
        bits += x
        x = np.log2(x)
    return float(bits)


def _int_bits(x) -> np.ndarray:
    """``ceil(log2 x)`` for ``x >= 1`` (0 for ``x <= 1``), element-wise."""
    x = np.asarray(x, dtype=float)
    out = np.zeros_like(x)
    big = x > 1
    out[big] = np.ceil(np.log2(x[big]) - 1e-12)
    return out


def block_code_cost(n1, n) -> np.ndarray:
    """Code length of binary blocks, ``C(D_ij) = n(D_ij) H(P_ij)`` (KDD 2004, Eq. for C_2).

    ``C = n1 log2(n / n1) + n0 log2(n / n0)`` with ``n0 = n - n1`` and ``0 log 0 = 0``.

    Parameters
    ----------
    n1 : array of int
        Ones per block.
    n : array of int, broadcastable to ``n1``
        Cells per block.

    Returns
    -------
    float array, shape of ``n1``
    """
    n1 = np.asarray(n1, dtype=float)
    n = np.broadcast_to(np.asarray(n, dtype=float), n1.shape)
    n0 = n - n1
    out = np.zeros(n1.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = np.where(n1 > 0, n1 * np.log2(n / n1), 0.0)
        t0 = np.where(n0 > 0, n0 * np.log2(n / n0), 0.0)
    out[...] = t1 + t0
    return out


@dataclass(frozen=True)
class CostBreakdown:
    """Total encoding cost of a cross-association, in bits (KDD 2004, Sec. 3.1).

    Attributes
    ----------
    total : float
        ``description + code`` (+ ``spatial`` when a graph prior is used).
    description : float
        ``log* k + log* l`` + group sizes ``sum_{i<k} ceil(log2 abar_i)`` (and for columns) +
        per-block ones counts ``sum_ij ceil(log2(a_i b_j + 1))``.
    code : float
        ``sum_ij n(D_ij) H(P_ij)``, the entropy-coded blocks.
    spatial : float
        ``spatial_weight x (number of graph edges between different column groups)``; 0
        without a graph.
    """

    total: float
    description: float
    code: float
    spatial: float = 0.0


def _membership_bits(sizes: np.ndarray) -> float:
    """``log2(n! / prod_i a_i!)``: which member goes to which group, given the sizes."""
    sizes = np.asarray(sizes, dtype=float)
    return float((gammaln(sizes.sum() + 1) - gammaln(sizes + 1).sum()) / np.log(2))


def _description_cost(a: np.ndarray, b: np.ndarray, labels=False) -> float:
    """Model bits: numbers of groups, group sizes and the ones count of every block.

    ``labels``: also the group memberships, ``log2 multinomial`` per axis; a bool for both
    axes or a pair (rows, columns).
    """
    lab_r, lab_c = (labels, labels) if isinstance(labels, bool) else labels
    bits = log_star(a.size) + log_star(b.size)
    for sizes in (a, b):
        s = np.sort(sizes)[::-1]
        g = s.size
        # abar_i = sum_{t >= i} a_t - g + i (1-based i): the largest a_i can be once the
        # larger ones are known and every later group keeps at least one member.
        abar = np.cumsum(s[::-1])[::-1] - g + np.arange(1, g + 1)
        bits += float(_int_bits(abar[:-1]).sum())
    bits += float(_int_bits(np.outer(a, b) + 1.0).sum())
    if lab_r:
        bits += _membership_bits(a)
    if lab_c:
        bits += _membership_bits(b)
    return bits


def total_cost(B, row_labels, column_labels, *, membership_cost=False) -> CostBreakdown:
    """Total MDL cost ``T`` of a given cross-association of a binary matrix.

    Parameters
    ----------
    B : (n_rows, n_cols) binary array or sparse matrix
    row_labels : (n_rows,) int array
    column_labels : (n_cols,) int array
    membership_cost : bool
        Include the code length of the group memberships (see :class:`CrossAssociations`).

    Returns
    -------
    CostBreakdown
        Empty groups are ignored (their labels are compacted first).
    """
    Bs = _check_binary(B)
    _, r = np.unique(np.asarray(row_labels), return_inverse=True)
    _, c = np.unique(np.asarray(column_labels), return_inverse=True)
    if r.size != Bs.shape[0] or c.size != Bs.shape[1]:
        raise ValueError("label lengths must match the matrix shape")
    N1 = _one_hot(r).T @ (Bs @ _one_hot(c))
    N1 = np.asarray(N1.todense()) if sp.issparse(N1) else np.asarray(N1)
    a, b = np.bincount(r).astype(float), np.bincount(c).astype(float)
    desc = _description_cost(a, b, membership_cost)
    code = float(block_code_cost(N1, np.outer(a, b)).sum())
    return CostBreakdown(total=desc + code, description=desc, code=code)


def _check_binary(B) -> sp.csr_matrix:
    """Validate a binary 2-D matrix and return it as float CSR."""
    if sp.issparse(B):
        M = sp.csr_matrix(B, dtype=float)
        vals = M.data
    else:
        A = np.asarray(B)
        if A.ndim != 2:
            raise ValueError(f"B must be a 2-D binary matrix, got {A.ndim} dimension(s)")
        if not (A.dtype == bool or np.issubdtype(A.dtype, np.number)):
            raise ValueError(f"B must be numeric or boolean, got dtype {A.dtype}")
        M = sp.csr_matrix(A.astype(float))
        vals = M.data
    if M.shape[0] < 2 or M.shape[1] < 2:
        raise ValueError(f"B must have at least 2 rows and 2 columns, got shape {M.shape}")
    if vals.size and not np.all((vals == 0) | (vals == 1)):
        raise ValueError("B must be binary (only 0 and 1 entries); binarise it first")
    M.eliminate_zeros()
    return M


def _one_hot(labels: np.ndarray, n_groups: int | None = None) -> sp.csr_matrix:
    g = int(labels.max()) + 1 if n_groups is None else n_groups
    return sp.csr_matrix(
        (np.ones(labels.size), (np.arange(labels.size), labels)), shape=(labels.size, g)
    )


def _counts(X, labels: np.ndarray, n_groups: int | None = None) -> np.ndarray:
    """``X @ onehot(labels)`` as a dense array: the ones of each row of X per group.

    X is a dense array or a CSR matrix; a dense one-hot right factor keeps the product a
    BLAS/``csr_matvecs`` call (O(nnz x groups)) instead of a sparse-sparse product.
    """
    g = int(labels.max()) + 1 if n_groups is None else n_groups
    C = np.zeros((labels.size, g), dtype=X.dtype)
    C[np.arange(labels.size), labels] = 1
    return np.asarray(X @ C, dtype=float)


def _onehot_dense(labels: np.ndarray, n_groups: int) -> np.ndarray:
    C = np.zeros((labels.size, n_groups))
    C[np.arange(labels.size), labels] = 1.0
    return C


def _dense(X) -> np.ndarray:
    return np.asarray(X.todense()) if sp.issparse(X) else np.asarray(X)


@dataclass
class _State:
    """A cross-association: labels, group sizes, block ones counts and its cost."""

    r: np.ndarray  # (m,) row labels 0..k-1
    c: np.ndarray  # (n,) column labels 0..l-1
    N1: np.ndarray  # (k, l) ones per block
    cost: CostBreakdown
    X1: np.ndarray | None = None  # (m, l) ones of each row per column group (cache)
    Y1: np.ndarray | None = None  # (n, k) ones of each column per row group (cache)

    @property
    def k(self) -> int:
        return int(self.N1.shape[0])

    @property
    def l(self) -> int:  # noqa: E743 - the paper's symbol
        return int(self.N1.shape[1])


class CrossAssociations(BaseEstimator):
    """Parameter-free co-clustering of a binary matrix by MDL (fully automatic cross-associations).

    Parameters
    ----------
    max_row_clusters, max_column_clusters : int or None
        Optional caps on k and l (None: no cap; the MDL search decides).
    max_shuffle_iter : int
        Maximum number of row/column reassignment rounds per call of the inner loop.
    split : {"any", "max"}
        Which group an outer step splits. ``"max"`` (KDD 2004): only the group of largest
        per-member entropy; if that split does not lower the cost, the step fails.
        ``"any"``: the other groups are tried next, in decreasing order of per-member entropy,
        each with the entropy-based and a spectral initialisation of the new group; when no
        single split helps, a joint row-and-column split is tried.
    max_split_candidates : int or None
        With ``split="any"``, how many groups (by decreasing per-member entropy) an outer
        step tries before it fails (None: all; the cost of a failed step grows with it).
    merge : bool
        After the split search, merge the pair of groups whose union lowers the cost most,
        while any does, and resume the search (not in KDD 2004; undoes splits that only
        fitted noise). ``split="max", merge=False`` is the published search.
    spatial : {None, "potts", "components", "potts+components"}
        Spatial constraint on the column groups, used when ``fit`` gets a ``graph`` (beyond the
        paper, its Sec. 6.2). ``"potts"`` adds ``spatial_weight`` bits per graph edge joining
        two different column groups to the cost minimised by every column step (a
        graph-regularised assignment); ``"components"`` splits each final column group into its
        connected components in the graph; ``"potts+components"`` does both.
    spatial_weight : float or "auto"
        Bits per cut edge for ``"potts"``. ``"auto"`` uses ``log2(n_cols)``: the price of
        encoding one group boundary by its position along the template.
    min_component_size : int
        For the ``components`` options: components smaller than this join their best-connected
        neighbour.
    tol : float
        A change is accepted only if it lowers the cost by more than ``tol`` bits.
    random_state : int, RandomState or None
        Only used when the split heuristic moves no row (or all rows) of the group being split;
        then a random half is moved.

    Attributes
    ----------
    row_labels_ : (n_rows,) int array
    column_labels_ : (n_cols,) int array
    n_row_clusters_, n_column_clusters_ : int
    block_counts_ : (k, l) int array
        Ones per block ``n_1(D_ij)``.
    block_density_ : (k, l) float array
        ``P_ij``.
    cost_ : CostBreakdown
        Final cost.
    cost_history_ : (n_steps,) float array
        Total cost (MDL, plus the spatial term with ``"potts"``) after the start (k = l = 1)
        and after every accepted outer step; non-increasing by construction.
    n_clusters_history_ : (n_steps, 2) int array
        (k, l) after each of those steps.
    mdl_cost_ : float
        The MDL cost ``T`` of the final labels without any spatial term (what
        :func:`total_cost` gives); differs from ``cost_.total`` when a spatial option changed
        the objective or the labels.

    Notes
    -----
    Cost (KDD 2004, Sec. 3.1): ``T = log* k + log* l + sum_{i<k} ceil(log2 abar_i) +
    sum_{j<l} ceil(log2 bbar_j) + sum_ij ceil(log2(a_i b_j + 1)) + sum_ij n(D_ij) H(P_ij)``,
    dropping the terms that do not depend on the grouping (``log* m + log* n`` and the row and
    column permutations). ``abar_i = sum_{t>=i} a_t - k + i`` with ``a`` sorted decreasingly.

    Inner loop (KDD 2004, Algorithm "ReGroup"/Shuffle): with the column groups fixed, each row
    ``x`` moves to the group ``i`` minimising ``sum_j n_1(x, j) log2(1/P_ij) + n_0(x, j)
    log2(1/(1 - P_ij))``, where ``n_1(x, j)`` counts its ones in column group ``j``; then the
    same for the columns with the rows fixed; repeated while the total cost decreases. All rows
    move at once (batch), using ``P`` of the current state: by Gibbs' inequality the code cost
    cannot increase (KDD 2004, Theorem 1). The per-row costs of all rows against all groups are
    one matrix product ``(B C) L1^T + (b - B C) L0^T`` with ``C`` the one-hot column labels.

    Outer loop (KDD 2004, Algorithm "CrossAssociation search"): start from ``k = l = 1``;
    alternately try ``k + 1`` and ``l + 1``: split the group with the largest per-row
    (per-column) entropy ``sum_j C(D_rj) / a_r``, moving to the new group each member whose
    removal lowers that per-row entropy, run the inner loop, and keep the result only if the
    total cost fell. Stop when a row and a column attempt have both failed in a row.
    ``split="max", merge=False, membership_cost=False`` is this published procedure.

    Deviations by default (each measured, ``benchmarks/README.md``, comparison):
    ``membership_cost=True`` adds
    ``log2(n! / prod_i a_i!)`` per axis, the code length of which member is in which group
    (the KDD cost charges a constant ``n log n`` for the permutation and so under-penalises
    splits by ``sum_i log2 a_i!``; with a wider search it ends below the planted truth with
    too many groups). ``split="any"`` retries failed steps on other groups, with a spectral
    initialisation too, then with a joint ``(k + 1, l + 1)`` split; ``merge=True`` merges
    groups while that lowers the cost. On planted blocks the published search stops
    16-1446 bits above the truth's cost; the default reaches it or a lower cost.

    With ``spatial="potts"`` the column step minimises ``T + w cut(columns)``; columns are
    updated one colour class of a proper graph colouring at a time, so that no two updated
    columns are neighbours and the objective still cannot increase. The column memberships are
    then paid for by the boundary term instead of the multinomial one.

    References
    ----------
    .. [1] D. Chakrabarti, S. Papadimitriou, D. S. Modha, C. Faloutsos, "Fully automatic
       cross-associations", Proc. 10th ACM SIGKDD, pp. 79-88, 2004.
    .. [2] Z. Lu et al., "A linear algebraic approach to intra-class shape analysis and its
       application in archaeological research", Sec. 5.2 and Algorithm 3; Sec. 6.2 (spatial
       constraints).
    .. [3] J. Rissanen, "A universal prior for integers and estimation by minimum description
       length", Annals of Statistics 11(2), 1983 (``log*``).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> B = np.zeros((40, 60), dtype=bool)
    >>> B[:20, :30] = rng.random((20, 30)) < 0.9
    >>> B[20:, 30:] = rng.random((20, 30)) < 0.9
    >>> est = CrossAssociations().fit(B)
    >>> est.n_row_clusters_, est.n_column_clusters_
    (2, 2)
    """

    def __init__(
        self,
        *,
        max_row_clusters=None,
        max_column_clusters=None,
        max_shuffle_iter=50,
        split="any",
        max_split_candidates=4,
        merge=True,
        membership_cost=True,
        spatial=None,
        spatial_weight="auto",
        min_component_size=1,
        tol=1e-6,
        random_state=None,
    ):
        self.max_row_clusters = max_row_clusters
        self.max_column_clusters = max_column_clusters
        self.max_shuffle_iter = max_shuffle_iter
        self.split = split
        self.max_split_candidates = max_split_candidates
        self.merge = merge
        self.membership_cost = membership_cost
        self.spatial = spatial
        self.spatial_weight = spatial_weight
        self.min_component_size = min_component_size
        self.tol = tol
        self.random_state = random_state

    # ------------------------------------------------------------------ public API
    def fit(self, B, y=None, *, graph=None):
        """Find row and column groups of a binary matrix minimising the total cost.

        Parameters
        ----------
        B : (n_rows, n_cols) binary array (bool or 0/1) or scipy sparse matrix
        y : ignored
        graph : (n_cols, n_cols) sparse or dense symmetric adjacency, optional
            Neighbour graph of the columns (template points), required by the ``spatial``
            options and ignored without one.

        Returns
        -------
        self

        Raises
        ------
        ValueError
            If B is not 2-D binary with at least 2 rows and columns; if ``spatial`` is not one
            of the choices, or is set without a graph; if the graph does not have shape
            (n_cols, n_cols), is not symmetric or has negative weights; if a parameter is out
            of range.
        """
        Bs = _check_binary(B)
        self._validate_params()
        m, n = Bs.shape
        # Dense float32 when it fits comfortably (BLAS products), CSR otherwise; counts of
        # ones are exact in float32 up to 2**24 per entry.
        if m * n <= 50_000_000:
            self._B = Bs.toarray().astype(np.float32)
            self._Bt = np.ascontiguousarray(self._B.T)
        else:
            self._B = Bs
            self._Bt = sp.csr_matrix(Bs.T)
        self._rng = check_random_state(self.random_state)
        self._big = 64.0 * (max(m, n) + 1)  # exceeds any feasible per-row/column code
        self._W = None
        self._w = 0.0
        self._colour = None
        if self.spatial is not None:
            if graph is None:
                raise ValueError(f"spatial={self.spatial!r} needs a column graph: fit(B, graph=W)")
            self._W = _as_adjacency(graph, n)
        if self.spatial in ("potts", "potts+components"):
            self._w = np.log2(n) if self.spatial_weight == "auto" else float(self.spatial_weight)
            self._colour = greedy_colouring(self._W)
        # With the Potts prior the column labels are paid for by their boundaries (w bits per
        # cut edge) instead of the multinomial code.
        mc = bool(self.membership_cost)
        self._labels_cost = (mc, mc and self._colour is None)
        self._kmax = m if self.max_row_clusters is None else int(self.max_row_clusters)
        self._lmax = n if self.max_column_clusters is None else int(self.max_column_clusters)

        st = self._make_state(np.zeros(m, dtype=np.int64), np.zeros(n, dtype=np.int64))
        history = [st.cost.total]
        kl = [(st.k, st.l)]

        def accept(cand):
            nonlocal st
            if cand is not None and cand.cost.total < st.cost.total - self.tol:
                st = cand
                history.append(st.cost.total)
                kl.append((st.k, st.l))
                return True
            return False

        while True:
            failures, axis = 0, 0
            while True:
                while failures < 2:
                    failures = 0 if accept(self._try_split(st, axis)) else failures + 1
                    axis = 1 - axis
                # A row split may pay off only together with a column split (and back):
                # with split="any", try both at once before giving up.
                if self.split != "any" or not accept(self._try_joint_split(st)):
                    break
                failures = 0
            merged = False
            if self.merge:
                while accept(self._try_merge(st)):
                    merged = True
            if not merged:
                break

        if self.spatial in ("components", "potts+components"):
            c = split_into_components(st.c, self._W, min_size=self.min_component_size)
            st = self._make_state(st.r, c)

        self.row_labels_ = st.r.copy()
        self.column_labels_ = st.c.copy()
        self.n_row_clusters_ = st.k
        self.n_column_clusters_ = st.l
        self.block_counts_ = np.rint(st.N1).astype(np.int64)
        a = np.bincount(st.r, minlength=st.k)
        b = np.bincount(st.c, minlength=st.l)
        self.block_density_ = st.N1 / np.outer(a, b)
        self.cost_ = st.cost
        self.cost_history_ = np.asarray(history)
        self.n_clusters_history_ = np.asarray(kl, dtype=np.int64)
        self.mdl_cost_ = total_cost(
            self._B, st.r, st.c, membership_cost=bool(self.membership_cost)
        ).total
        for attr in ("_B", "_Bt", "_rng", "_W", "_colour"):
            delattr(self, attr)
        return self

    def reordered(self, B):
        """Return B with rows and columns sorted by group, and the two permutations.

        Parameters
        ----------
        B : (n_rows, n_cols) array

        Returns
        -------
        B_perm : (n_rows, n_cols) array
        row_order : (n_rows,) int array
        column_order : (n_cols,) int array
        """
        ro = np.argsort(self.row_labels_, kind="stable")
        co = np.argsort(self.column_labels_, kind="stable")
        X = B.toarray() if sp.issparse(B) else np.asarray(B)
        return X[np.ix_(ro, co)], ro, co

    # ------------------------------------------------------------------ internals
    def _validate_params(self):
        if self.max_split_candidates is not None and int(self.max_split_candidates) < 1:
            raise ValueError(
                f"max_split_candidates must be >= 1 or None, got {self.max_split_candidates!r}"
            )
        if self.split not in ("max", "any"):
            raise ValueError(f"split must be 'max' or 'any', got {self.split!r}")
        if self.spatial not in _SPATIAL_CHOICES:
            raise ValueError(f"spatial must be one of {_SPATIAL_CHOICES}, got {self.spatial!r}")
        if not (self.spatial_weight == "auto" or float(self.spatial_weight) >= 0):
            raise ValueError(f"spatial_weight must be >= 0 or 'auto', got {self.spatial_weight!r}")
        for name in ("max_row_clusters", "max_column_clusters"):
            v = getattr(self, name)
            if v is not None and int(v) < 1:
                raise ValueError(f"{name} must be a positive integer or None, got {v!r}")
        if int(self.max_shuffle_iter) < 1:
            raise ValueError(f"max_shuffle_iter must be >= 1, got {self.max_shuffle_iter!r}")
        if int(self.min_component_size) < 1:
            raise ValueError(f"min_component_size must be >= 1, got {self.min_component_size!r}")
        if not float(self.tol) >= 0:
            raise ValueError(f"tol must be >= 0, got {self.tol!r}")

    def _cut(self, c: np.ndarray) -> float:
        if self._W is None or self._w == 0.0:
            return 0.0
        W = self._W
        diff = c[W.indices] != np.repeat(c, np.diff(W.indptr))
        return 0.5 * float(W.data[diff].sum())

    def _make_state(self, r, c, X1=None, Y1=None) -> _State:
        """State of labels (r, c), compacted; X1 / Y1 are count caches for these r / c."""
        ur, r = np.unique(r, return_inverse=True)
        uc, c = np.unique(c, return_inverse=True)
        if X1 is not None:
            X1 = X1[:, uc]
        if Y1 is not None:
            Y1 = Y1[:, ur]
        if X1 is None and Y1 is None:
            X1 = _counts(self._B, c)
        if X1 is not None:
            N1 = _onehot_dense(r, ur.size).T @ X1
        else:
            N1 = (_onehot_dense(c, uc.size).T @ Y1).T
        st = self._state_from(r, c, N1)
        st.X1, st.Y1 = X1, Y1
        return st

    def _row_counts(self, st: _State) -> np.ndarray:
        if st.X1 is None:
            st.X1 = _counts(self._B, st.c, st.l)
        return st.X1

    def _col_counts(self, st: _State) -> np.ndarray:
        if st.Y1 is None:
            st.Y1 = _counts(self._Bt, st.r, st.k)
        return st.Y1

    def _state_from(self, r, c, N1) -> _State:
        a = np.bincount(r, minlength=N1.shape[0]).astype(float)
        b = np.bincount(c, minlength=N1.shape[1]).astype(float)
        desc = _description_cost(a, b, self._labels_cost)
        code = float(block_code_cost(N1, np.outer(a, b)).sum())
        spat = self._w * self._cut(c)
        return _State(r, c, N1, CostBreakdown(desc + code + spat, desc, code, spat))

    def _log_costs(self, N1, a, b):
        """-log2 P and -log2(1 - P) per block; BIG where a symbol has probability 0."""
        n = np.outer(a, b)
        with np.errstate(divide="ignore", invalid="ignore"):
            P = np.where(n > 0, N1 / n, 0.0)
            L1 = np.where(P > 0, -np.log2(P), self._big)
            L0 = np.where(P < 1, -np.log2(1.0 - P), self._big)
        empty = n <= 0
        L1[empty] = self._big
        L0[empty] = self._big
        return L1, L0

    def _reassign_rows(self, st: _State) -> _State:
        """Batch row step of the inner loop (column groups fixed)."""
        a = np.bincount(st.r, minlength=st.k).astype(float)
        b = np.bincount(st.c, minlength=st.l).astype(float)
        X1 = self._row_counts(st)  # (m, l) ones of each row per column group
        L1, L0 = self._log_costs(st.N1, a, b)
        cost = X1 @ L1.T + (b[None, :] - X1) @ L0.T  # (m, k)
        cost[np.arange(cost.shape[0]), st.r] -= 1e-9  # ties: stay
        r = np.argmin(cost, axis=1)
        return self._make_state(r, st.c, X1=X1)

    def _reassign_columns(self, st: _State) -> _State:
        """Column step of the inner loop (row groups fixed), optionally graph-regularised."""
        a = np.bincount(st.r, minlength=st.k).astype(float)
        Y1 = self._col_counts(st)  # (n, k) ones of each column per row group
        if self._colour is None:
            b = np.bincount(st.c, minlength=st.l).astype(float)
            L1, L0 = self._log_costs(st.N1.T, b, a)  # (l, k)
            cost = Y1 @ L1.T + (a[None, :] - Y1) @ L0.T  # (n, l)
            cost[np.arange(cost.shape[0]), st.c] -= 1e-9
            return self._make_state(st.r, np.argmin(cost, axis=1), Y1=Y1)
        c = st.c.copy()
        N1T = st.N1.T.copy()  # (l, k)
        W = self._W
        for colour in range(int(self._colour.max()) + 1):
            idx = np.flatnonzero(self._colour == colour)
            b = np.bincount(c, minlength=st.l).astype(float)
            L1, L0 = self._log_costs(N1T, b, a)
            cost = Y1[idx] @ L1.T + (a[None, :] - Y1[idx]) @ L0.T
            nb = _counts(W[idx], c, st.l)  # neighbour weight per group
            cost += self._w * (nb.sum(axis=1, keepdims=True) - nb)
            cost[np.arange(idx.size), c[idx]] -= 1e-9
            new = np.argmin(cost, axis=1)
            moved = new != c[idx]
            if moved.any():
                mi = idx[moved]
                np.add.at(N1T, c[mi], -Y1[mi])
                np.add.at(N1T, new[moved], Y1[mi])
                c[mi] = new[moved]
        return self._make_state(st.r, c, Y1=Y1)

    def _shuffle(self, st: _State) -> _State:
        """Inner loop: alternate row and column steps while the total cost decreases."""
        for _ in range(int(self.max_shuffle_iter)):
            improved = False
            for step in (self._reassign_rows, self._reassign_columns):
                new = step(st)
                if new.cost.total < st.cost.total - self.tol:
                    st, improved = new, True
            if not improved:
                break
        return st

    def _try_split(self, st: _State, axis: int) -> _State | None:
        """One outer step ``k + 1`` (axis 0) or ``l + 1`` (axis 1): split, then shuffle.

        ``split="max"`` tries only the group of largest per-member entropy (KDD 2004);
        ``split="any"`` falls back to the other groups, in decreasing order of per-member
        entropy, until one split lowers the cost.
        """
        order = self._split_order(st, axis)
        if order is None:
            return None
        if self.split == "max":
            order = order[:1]
        elif self.max_split_candidates is not None:
            order = order[: int(self.max_split_candidates)]
        for g in order:
            for init in ("entropy", "profile") if self.split == "any" else ("entropy",):
                cand = self._split(st, axis, int(g), init)
                if cand is None:
                    continue
                cand = self._shuffle(cand)
                if cand.cost.total < st.cost.total - self.tol:
                    return cand
        return None

    def _try_joint_split(self, st: _State) -> _State | None:
        """``(k + 1, l + 1)`` in one step (not in KDD 2004).

        Splits each pair among the three row and three column groups of largest per-member
        entropy, shuffles, and returns the cheapest result if it lowers the cost.
        """
        ro, co = self._split_order(st, 0), self._split_order(st, 1)
        if ro is None or co is None:
            return None
        best = None
        for gr, gc in itertools.product(ro[:3], co[:3]):
            for init in ("entropy", "profile"):
                cand = self._split(st, 0, int(gr), init)
                if cand is None:
                    continue
                # the column labels are unchanged by a row split, so gc still names the group
                cand = self._split(cand, 1, int(gc), init)
                if cand is None:
                    continue
                cand = self._shuffle(cand)
                if cand.cost.total < st.cost.total - self.tol and (
                    best is None or cand.cost.total < best.cost.total
                ):
                    best = cand
        return best

    def _try_merge(self, st: _State) -> _State | None:
        """Best merge of two row groups or two column groups, then shuffle (not in KDD 2004).

        Undoes splits that only fitted noise. The cost of every pairwise merge on each axis is
        evaluated from the block counts alone (no pass over the data); the best one is taken
        if it lowers the total cost.
        """
        a = np.bincount(st.r, minlength=st.k).astype(float)
        b = np.bincount(st.c, minlength=st.l).astype(float)
        best, best_cost = None, st.cost.total - self.tol
        for axis in (0, 1):
            N1 = st.N1 if axis == 0 else st.N1.T
            s, o = (a, b) if axis == 0 else (b, a)
            g = s.size
            for i in range(g):
                for j in range(i + 1, g):
                    keep = np.ones(g, dtype=bool)
                    keep[j] = False
                    N1m = N1[keep].copy()
                    sm = s[keep].copy()
                    ii = i - (j < i)
                    N1m[ii] += N1[j]
                    sm[ii] += s[j]
                    mc = self._labels_cost
                    if axis == 0:
                        desc = _description_cost(sm, o, mc)
                    else:
                        desc = _description_cost(o, sm, mc)
                    cost = desc + float(block_code_cost(N1m, np.outer(sm, o)).sum())
                    if self._w:
                        c = np.where(st.c == j, i, st.c) if axis == 1 else st.c
                        cost += self._w * self._cut(c)
                    if cost < best_cost:
                        best, best_cost = (axis, i, j), cost
        if best is None:
            return None
        axis, i, j = best
        if axis == 0:
            cand = self._make_state(np.where(st.r == j, i, st.r), st.c, X1=st.X1)
        else:
            cand = self._make_state(st.r, np.where(st.c == j, i, st.c), Y1=st.Y1)
        return self._shuffle(cand)

    def _split_order(self, st: _State, axis: int):
        """Groups of at least two members by decreasing per-member entropy (None: no split)."""
        if axis == 0:
            labels, others, N1, cap = st.r, st.c, st.N1, self._kmax
        else:
            labels, others, N1, cap = st.c, st.r, st.N1.T, self._lmax
        g = N1.shape[0]
        if g >= cap:
            return None
        sizes = np.bincount(labels, minlength=g).astype(float)
        osizes = np.bincount(others, minlength=N1.shape[1]).astype(float)
        per_member = block_code_cost(N1, np.outer(sizes, osizes)).sum(axis=1) / sizes
        order = np.argsort(-per_member, kind="stable")
        order = order[sizes[order] >= 2]
        return order if order.size else None

    def _split(self, st: _State, axis: int, top: int, init: str = "entropy") -> _State | None:
        """Outer-loop split: a new group from the members of group ``top``.

        ``init="entropy"`` (KDD 2004): move each member whose removal lowers the group's
        per-member entropy. ``init="profile"``: split the members by the sign of the leading
        principal component of their densities per group of the other axis (2-way spectral
        split, tried by ``split="any"`` when the first does not lower the cost).
        """
        if axis == 0:
            labels, others, N1, X = st.r, st.c, st.N1, self._B
        else:
            labels, others, N1, X = st.c, st.r, st.N1.T, self._Bt
        g = N1.shape[0]
        sizes = np.bincount(labels, minlength=g).astype(float)
        osizes = np.bincount(others, minlength=N1.shape[1]).astype(float)
        per_member = block_code_cost(N1, np.outer(sizes, osizes)).sum(axis=1) / sizes
        members = np.flatnonzero(labels == top)
        Xm = _counts(X[members], others, N1.shape[1])  # (a_r, l)
        a_r = sizes[top]
        without = block_code_cost(N1[top][None, :] - Xm, (a_r - 1) * osizes[None, :]).sum(axis=1)
        move = without / (a_r - 1) < per_member[top]
        if init == "profile":
            prof = Xm / np.maximum(osizes, 1.0)[None, :]
            prof = prof - prof.mean(axis=0)
            if not np.any(prof):
                return None
            u = np.linalg.svd(prof, full_matrices=False)[0][:, 0]
            move = u > 0
        if move.all() or not move.any():
            move = np.zeros(members.size, dtype=bool)
            move[self._rng.permutation(members.size)[: members.size // 2]] = True
        new_labels = labels.copy()
        new_labels[members[move]] = g
        if axis == 0:
            return self._make_state(new_labels, st.c, X1=st.X1)
        return self._make_state(st.r, new_labels, Y1=st.Y1)
