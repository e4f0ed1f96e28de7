"""A pure-Python reference of tandem's GP, exact moment matching and GP-ADF step, written from
../shared/math-spec.md §3, §5 (the (MM4) form, not the (MM4') form) and §6, for checking the C
API through ctypes. Small dense matrices as lists of lists; no speed intended."""

import math


def solve(A, b):
    """x with A x = b (Gaussian elimination with partial pivoting); b a vector or a matrix."""
    n = len(A)
    vec = not isinstance(b[0], list)
    B = [[v] for v in b] if vec else [list(r) for r in b]
    M = [list(A[i]) + B[i] for i in range(n)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(M[r][c]))
        M[c], M[p] = M[p], M[c]
        for r in range(n):
            if r != c:
                f = M[r][c] / M[c][c]
                M[r] = [x - f * y for x, y in zip(M[r], M[c])]
    X = [[v / M[i][i] for v in M[i][n:]] for i in range(n)]
    return [r[0] for r in X] if vec else X


def det(A):
    n = len(A)
    M = [list(r) for r in A]
    d = 1.0
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(M[r][c]))
        if p != c:
            M[c], M[p] = M[p], M[c]
            d = -d
        d *= M[c][c]
        for r in range(c + 1, n):
            f = M[r][c] / M[c][c]
            M[r] = [x - f * y for x, y in zip(M[r], M[c])]
    return d


def matmul(A, B):
    return [[sum(a * b for a, b in zip(row, col)) for col in zip(*B)] for row in A]


def transpose(A):
    return [list(c) for c in zip(*A)]


def add(A, B, s=1.0):
    return [[a + s * b for a, b in zip(ra, rb)] for ra, rb in zip(A, B)]


def eye(n):
    return [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]


class RefGp:
    """E independent SE-ARD GPs with zero prior mean: (K1), (G1), (G2)."""

    def __init__(self, X, Y, ell, sf, sn):
        self.X, self.ell, self.sf2, self.sn2 = X, ell, [s * s for s in sf], [s * s for s in sn]
        self.n, self.d, self.e = len(X), len(X[0]), len(Y[0])
        self.iK, self.beta = [], []
        for a in range(self.e):
            K = [[self.k(a, xi, xj) + (self.sn2[a] if i == j else 0.0) for j, xj in enumerate(X)]
                 for i, xi in enumerate(X)]
            self.iK.append(solve(K, eye(self.n)))
            self.beta.append(solve(K, [y[a] for y in Y]))

    def k(self, a, x, z):
        return self.sf2[a] * math.exp(-0.5 * sum(((u - v) / l) ** 2 for u, v, l in zip(x, z, self.ell[a])))

    def predict(self, x):
        mean, var = [], []
        for a in range(self.e):
            ks = [self.k(a, xi, x) for xi in self.X]
            mean.append(sum(b * k for b, k in zip(self.beta[a], ks)))
            var.append(self.sf2[a] - sum(ks[i] * self.iK[a][i][j] * ks[j] for i in range(self.n) for j in range(self.n)))
        return mean, var

    def moments(self, mu, S, with_noise=True):
        """(MM1)-(MM6) at x ~ N(mu, S): M (e), V (e×e), C = Cov[x, g(x)] (d×e)."""
        d, e, n = self.d, self.e, self.n
        nu = [[xi[k] - mu[k] for k in range(d)] for xi in self.X]
        Lam = [[[self.ell[a][k] ** 2 if k == j else 0.0 for j in range(d)] for k in range(d)] for a in range(e)]
        iLam = [[[1.0 / self.ell[a][k] ** 2 if k == j else 0.0 for j in range(d)] for k in range(d)] for a in range(e)]
        M, q = [], []
        C = [[0.0] * e for _ in range(d)]
        for a in range(e):
            SL = add(S, Lam[a])
            c = self.sf2[a] / math.sqrt(det(add(matmul(S, iLam[a]), eye(d))))
            qa = []
            for v in nu:
                w = solve(SL, v)
                qa.append(c * math.exp(-0.5 * sum(x * y for x, y in zip(v, w))))
            q.append(qa)
            M.append(sum(b * x for b, x in zip(self.beta[a], qa)))
            s = [sum(self.beta[a][i] * qa[i] * nu[i][k] for i in range(n)) for k in range(d)]
            col = matmul(S, [[v] for v in solve(SL, s)])
            for k in range(d):
                C[k][a] = col[k][0]
        V = [[0.0] * e for _ in range(e)]
        for a in range(e):
            for b in range(e):
                R = add(matmul(S, add(iLam[a], iLam[b])), eye(d))
                cR = 1.0 / math.sqrt(det(R))
                ka = [self.k(a, xi, mu) for xi in self.X]
                kb = [self.k(b, xi, mu) for xi in self.X]
                Q = [[0.0] * n for _ in range(n)]
                for i in range(n):
                    for j in range(n):
                        z = [iLam[a][k][k] * nu[i][k] + iLam[b][k][k] * nu[j][k] for k in range(d)]
                        Sz = [sum(S[r][c] * z[c] for c in range(d)) for r in range(d)]
                        w = solve(R, Sz)
                        Q[i][j] = ka[i] * kb[j] * cR * math.exp(0.5 * sum(x * y for x, y in zip(z, w)))
                v = sum(self.beta[a][i] * Q[i][j] * self.beta[b][j] for i in range(n) for j in range(n)) - M[a] * M[b]
                if a == b:
                    v += self.sf2[a] - sum(self.iK[a][i][j] * Q[j][i] for i in range(n) for j in range(n))
                    if with_noise:
                        v += self.sn2[a]
                V[a][b] = v
        return M, V, C


def gpadf_step(f, h, m, P, pi, Sigma_pi, delta_targets):
    """(P1)/(P2) then (U1)-(U5) of math-spec §6."""
    D = len(m)
    Mf, Vf, Cf = f.moments(m, P)
    if delta_targets:
        mp = [a + b for a, b in zip(m, Mf)]
        Pp = add(add(add(P, Vf), Cf), transpose(Cf))
    else:
        mp, Pp = Mf, Vf
    Pp = [[0.5 * (Pp[i][j] + Pp[j][i]) for j in range(D)] for i in range(D)]
    mh, Sh, Cxh = h.moments(mp, Pp)
    S = add(Sh, Sigma_pi)
    KT = solve(S, transpose(Cxh))                    # (S^-1 Cxh^T) = K^T, F×D
    innov = [a - b for a, b in zip(pi, mh)]
    mk = [mp[i] + sum(KT[r][i] * innov[r] for r in range(len(pi))) for i in range(D)]
    Pk = add(Pp, matmul(Cxh, KT), -1.0)
    Pk = [[0.5 * (Pk[i][j] + Pk[j][i]) for j in range(D)] for i in range(D)]
    return mk, Pk


DELTA, ABSOLUTE, ADVANCE = 0, 1, 2   # enum tandem_target


def gpadf_step_targets(f, h, m, P, pi, Sigma_pi, targets, advanced_inputs=False):
    """The same step with one convention per output of f (math-spec §6 (P1)/(P2), and the
    advance of include/tandem/filter/gp_adf.hpp): ξ_k = A ξ_{k−1} + g(x), A = diag(a) +
    Σ_{i advance} e_i e_{i+1}ᵀ with a_i = 0 for an absolute output, 1 otherwise; x = ξ_{k−1},
    or with advanced inputs x = B ξ_{k−1}, B = I + Σ_{i advance} e_i e_{i+1}ᵀ. The moments are
    those of g at N(B m, B P Bᵀ): m_p = A m + M, P_p = A P Aᵀ + V + L C + (L C)ᵀ with C =
    Cov[x, g] and L = A (x = ξ) or L = diag(a) (x = B ξ, as Cov[ξ, g] = B⁻¹ C and A B⁻¹ = diag(a))."""
    D = len(m)
    A0 = [[(0.0 if targets[i] == ABSOLUTE else 1.0) if i == j else 0.0 for j in range(D)] for i in range(D)]
    A, B = [list(r) for r in A0], eye(D)
    for i, t in enumerate(targets):
        if t == ADVANCE:
            A[i][i + 1] = 1.0
            B[i][i + 1] = 1.0
    if advanced_inputs:
        mx = [sum(B[i][j] * m[j] for j in range(D)) for i in range(D)]
        Px = matmul(matmul(B, P), transpose(B))
        Mf, Vf, Cf = f.moments(mx, Px)
        LC = matmul(A0, Cf)
    else:
        Mf, Vf, Cf = f.moments(m, P)
        LC = matmul(A, Cf)
    mp = [sum(A[i][j] * m[j] for j in range(D)) + Mf[i] for i in range(D)]
    Pp = add(add(add(matmul(matmul(A, P), transpose(A)), Vf), LC), transpose(LC))
    Pp = [[0.5 * (Pp[i][j] + Pp[j][i]) for j in range(D)] for i in range(D)]
    mh, Sh, Cxh = h.moments(mp, Pp)
    S = add(Sh, Sigma_pi)
    KT = solve(S, transpose(Cxh))
    innov = [a - b for a, b in zip(pi, mh)]
    mk = [mp[i] + sum(KT[r][i] * innov[r] for r in range(len(pi))) for i in range(D)]
    Pk = add(Pp, matmul(Cxh, KT), -1.0)
    Pk = [[0.5 * (Pk[i][j] + Pk[j][i]) for j in range(D)] for i in range(D)]
    return mk, Pk
