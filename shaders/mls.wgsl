// Order-2 MLS in 2D (prepended to the pipelines that need it, after common.wgsl): assembly of the
// 5 × 5 matrix on offsets scaled by h_mls, LDLᵀ with the Jacobi pseudo-inverse as fallback, and
// the projected rows (∂x, ∂y, ∇²) of the stencil, as src/mls.rs `stencil_row_projected` with
// `grad_lap_projection`. The pipeline declares `sorted`, `cell_start` (cell order).

struct MlsRows {
    // P = proj · diag(h^-|α|) · M⁻¹: rows ∂x, ∂y, ∇² applied to w p(y).
    gx: array<f32, 5>,
    gy: array<f32, 5>,
    lap: array<f32, 5>,
    // MLS_LDLT, MLS_FALLBACK (pseudo-inverse after an LDLᵀ failure, auto), MLS_JACOBI
    // (pseudo-inverse), MLS_SINGULAR (ldlt), MLS_NONFINITE (non-finite matrix).
    status: u32,
    pivot: u32,
    pivot_value: f32,
    in_support: u32,
    // Of those, the neighbours at least min_mls_offset · h_mls from the centre.
    spread: u32,
}

fn basis2(y: vec2<f32>) -> array<f32, 5> {
    return array<f32, 5>(y.x, y.y, 0.5 * y.x * y.x, y.x * y.y, 0.5 * y.y * y.y);
}

// The loaded neighbour k of cell order, mirrored through the walls m.
fn nb_load(k: u32, m: vec2<i32>) -> Sorted {
    var s = sorted[k];
    s.pos = mirror(m, s.pos);
    s.vel = mirror_velocity(m, s.vel);
    return s;
}

fn cell_range(c: vec2<i32>) -> vec2<u32> {
    if (!cell_valid(c)) { return vec2<u32>(0u, 0u); }
    let id = cell_id(c);
    return vec2<u32>(cell_start[id], cell_start[id + 1u]);
}

// The MLS weight times the basis, w_ij p(y_ji), for the offset y = (x_j − x_i)/h_mls (zero
// outside the support).
fn mls_pw(y: vec2<f32>, vol: f32, norm: f32) -> array<f32, 5> {
    let q2 = dot(y, y);
    if (!(q2 < 4.0)) { return array<f32, 5>(0.0, 0.0, 0.0, 0.0, 0.0); }
    let w = vol * norm * wendland_w(sqrt(q2));
    let p = basis2(y);
    return array<f32, 5>(w * p[0], w * p[1], w * p[2], w * p[3], w * p[4]);
}

fn jacobi_pinv(m: array<array<f32, 5>, 5>, eps: f32) -> array<array<f32, 5>, 5> {
    var a = m;
    for (var i = 0u; i < 5u; i++) {
        for (var j = 0u; j < i; j++) { a[j][i] = a[i][j]; }
    }
    var v: array<array<f32, 5>, 5>;
    for (var i = 0u; i < 5u; i++) {
        for (var j = 0u; j < 5u; j++) { v[i][j] = select(0.0, 1.0, i == j); }
    }
    let tiny = F32_EPSILON * F32_EPSILON;
    for (var sweep = 0u; sweep < 60u; sweep++) {
        var off = 0.0;
        var diag = 0.0;
        for (var i = 0u; i < 5u; i++) {
            diag += a[i][i] * a[i][i];
            for (var j = 0u; j < i; j++) { off += a[i][j] * a[i][j]; }
        }
        if (off <= tiny * diag || off == 0.0) { break; }
        for (var p = 0u; p < 5u; p++) {
            for (var q = p + 1u; q < 5u; q++) {
                let apq = a[p][q];
                if (apq == 0.0) { continue; }
                let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
                var t = 0.0;
                if (is_finite(theta)) {
                    let s = select(-1.0, 1.0, theta >= 0.0);
                    t = s / (abs(theta) + sqrt(theta * theta + 1.0));
                }
                if (t == 0.0) {
                    a[p][q] = 0.0;
                    a[q][p] = 0.0;
                    continue;
                }
                let c = 1.0 / sqrt(t * t + 1.0);
                let s = t * c;
                for (var k = 0u; k < 5u; k++) {
                    let akp = a[k][p];
                    let akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for (var k = 0u; k < 5u; k++) {
                    let apk = a[p][k];
                    let aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                a[p][q] = 0.0;
                a[q][p] = 0.0;
                for (var k = 0u; k < 5u; k++) {
                    let vkp = v[k][p];
                    let vkq = v[k][q];
                    v[k][p] = c * vkp - s * vkq;
                    v[k][q] = s * vkp + c * vkq;
                }
            }
        }
    }
    var ep: array<f32, 5>;
    for (var k = 0u; k < 5u; k++) {
        let e = a[k][k];
        ep[k] = 0.0;
        if (abs(e) >= eps && e != 0.0) { ep[k] = 1.0 / e; }
    }
    var mp: array<array<f32, 5>, 5>;
    for (var i = 0u; i < 5u; i++) {
        for (var j = 0u; j <= i; j++) {
            var s = 0.0;
            for (var k = 0u; k < 5u; k++) { s += v[i][k] * ep[k] * v[j][k]; }
            mp[i][j] = s;
            mp[j][i] = s;
        }
    }
    return mp;
}

// The stencil rows of the centre at cell-order index ks.
fn mls_rows(ks: u32) -> MlsRows {
    var out: MlsRows;
    out.status = MLS_LDLT;
    out.pivot = 0u;
    out.pivot_value = 0.0;
    out.in_support = 0u;
    out.spread = 0u;
    let xi = sorted[ks].pos;
    let inv_h = 1.0 / params.h_mls;
    let norm = SIGMA2 * (inv_h * inv_h);
    let r2max = (2.0 * params.h) * (2.0 * params.h);
    var m: array<array<f32, 5>, 5>;
    for (var a = 0u; a < 5u; a++) {
        for (var b = 0u; b < 5u; b++) { m[a][b] = 0.0; }
    }
    let side = wall_side(xi);
    for (var img = 0u; img < 4u; img++) {
        let im = image_of(img, side);
        if (im.z == 0) { continue; }
        let cc = cell_coords(mirror(im.xy, xi));
        for (var dy = -1; dy <= 1; dy++) {
            for (var dx = -1; dx <= 1; dx++) {
                let rg = cell_range(cc + vec2<i32>(dx, dy));
                for (var k = rg.x; k < rg.y; k++) {
                    let x = xi - mirror(im.xy, sorted[k].pos);
                    if (!(x.x * x.x + x.y * x.y < r2max)) { continue; }
                    let nb = nb_load(k, im.xy);
                    let y = (nb.pos - xi) * inv_h;
                    let q2 = dot(y, y);
                    if (!(q2 < 4.0)) { continue; }
                    let w = (nb.mass / nb.rho) * norm * wendland_w(sqrt(q2));
                    let p = basis2(y);
                    for (var a = 0u; a < 5u; a++) {
                        let wpa = w * p[a];
                        for (var b = 0u; b <= a; b++) { m[a][b] += wpa * p[b]; }
                    }
                    if (!(img == 0u && k == ks)) {
                        out.in_support += 1u;
                        if (q2 >= params.min_offset2) { out.spread += 1u; }
                    }
                }
            }
        }
    }
    // Non-finite entries fail in every solver.
    for (var a = 0u; a < 5u; a++) {
        for (var b = 0u; b <= a; b++) {
            if (!is_finite(m[a][b])) {
                out.status = MLS_NONFINITE;
                out.pivot = a * 8u + b;
                return out;
            }
        }
    }
    let eps = params.eps;
    var inv: array<array<f32, 5>, 5>;
    var use_jacobi = params.solver == SOLVER_JACOBI;
    if (!use_jacobi) {
        // LDLᵀ (as solve::ldlt).
        var l: array<array<f32, 5>, 5>;
        var d: array<f32, 5>;
        var dinv: array<f32, 5>;
        for (var a = 0u; a < 5u; a++) {
            d[a] = 0.0;
            dinv[a] = 0.0;
            for (var b = 0u; b < 5u; b++) { l[a][b] = 0.0; }
        }
        var failed = false;
        for (var j = 0u; j < 5u; j++) {
            var dj = m[j][j];
            for (var k = 0u; k < j; k++) { dj -= l[j][k] * l[j][k] * d[k]; }
            if (!(dj >= eps)) {
                failed = true;
                out.pivot = j;
                out.pivot_value = dj;
                break;
            }
            d[j] = dj;
            dinv[j] = 1.0 / dj;
            for (var i = j + 1u; i < 5u; i++) {
                var s = m[i][j];
                for (var k = 0u; k < j; k++) { s -= l[i][k] * l[j][k] * d[k]; }
                l[i][j] = s * dinv[j];
            }
        }
        if (failed) {
            if (params.solver == SOLVER_LDLT) {
                out.status = MLS_SINGULAR;
                return out;
            }
            use_jacobi = true;
            out.status = MLS_FALLBACK;
        } else {
            for (var c = 0u; c < 5u; c++) {
                var x: array<f32, 5>;
                for (var i = 0u; i < 5u; i++) {
                    var s = select(0.0, 1.0, i == c);
                    for (var k = 0u; k < i; k++) { s -= l[i][k] * x[k]; }
                    x[i] = s;
                }
                for (var i = 0u; i < 5u; i++) { x[i] *= dinv[i]; }
                for (var ii = 0u; ii < 5u; ii++) {
                    let i = 4u - ii;
                    var s = x[i];
                    for (var k = i + 1u; k < 5u; k++) { s -= l[k][i] * x[k]; }
                    x[i] = s;
                }
                for (var r = 0u; r < 5u; r++) { inv[r][c] = x[r]; }
            }
            for (var r = 0u; r < 5u; r++) {
                for (var c = r + 1u; c < 5u; c++) {
                    let a = (inv[r][c] + inv[c][r]) * 0.5;
                    inv[r][c] = a;
                    inv[c][r] = a;
                }
            }
        }
    } else {
        out.status = MLS_JACOBI;
    }
    if (use_jacobi) { inv = jacobi_pinv(m, eps); }
    let s1 = inv_h;
    let s2 = inv_h * inv_h;
    for (var a = 0u; a < 5u; a++) {
        out.gx[a] = s1 * inv[0][a];
        out.gy[a] = s1 * inv[1][a];
        out.lap[a] = s2 * inv[2][a] + s2 * inv[4][a];
    }
    return out;
}

fn rows_apply(r: MlsRows, pw: array<f32, 5>) -> vec3<f32> {
    var o = vec3<f32>(0.0, 0.0, 0.0);
    for (var a = 0u; a < 5u; a++) {
        o.x += r.gx[a] * pw[a];
        o.y += r.gy[a] * pw[a];
        o.z += r.lap[a] * pw[a];
    }
    return o;
}
