//! The cell grid and the kd-tree give exactly the brute-force neighbour lists.

use mlsph::Real;
use mlsph::neighbors::{
    CellGrid, ListBuffers, NeighborError, NeighborList, cell_list, cell_list_unsorted,
    cell_list_unsorted_into, kd_tree_list,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Checks the CSR invariants: offsets, sorted rows, self included.
fn check_shape(list: &NeighborList, n: usize) {
    assert_eq!(list.len(), n);
    assert_eq!(list.offsets.len(), n + 1);
    assert_eq!(list.offsets[0], 0);
    assert_eq!(*list.offsets.last().unwrap(), list.indices.len());
    for i in 0..n {
        let row = list.neighbors(i);
        assert!(
            row.windows(2).all(|w| w[0] < w[1]),
            "row {i} not strictly ascending"
        );
        assert!(
            row.binary_search(&(i as u32)).is_ok(),
            "row {i} misses itself"
        );
        assert!(row.iter().all(|&j| (j as usize) < n));
    }
}

/// Checks the grid's permutation and cell offsets.
fn check_grid<T: Real, const D: usize>(grid: &CellGrid<D>, points: &[[T; D]]) {
    let n = points.len();
    assert_eq!(grid.len(), n);
    assert_eq!(grid.order.len(), n);
    assert_eq!(grid.cells.len(), n);
    let mut seen = vec![false; n];
    for &i in &grid.order {
        assert!(!seen[i as usize], "order is not a permutation");
        seen[i as usize] = true;
    }
    assert!(seen.iter().all(|&s| s));
    for w in grid.order.windows(2) {
        let (a, b) = (grid.cells[w[0] as usize], grid.cells[w[1] as usize]);
        assert!(
            a < b || (a == b && w[0] < w[1]),
            "not stably sorted by cell"
        );
    }
    assert_eq!(grid.cell_start.len(), grid.n_cells() + 1);
    assert_eq!(grid.cell_start[0], 0);
    assert_eq!(*grid.cell_start.last().unwrap(), n);
    assert_eq!(grid.n_cells(), grid.dims().iter().product::<usize>());
    for c in 0..grid.n_cells() {
        for &i in grid.particles_in_cell(c) {
            assert_eq!(grid.cells[i as usize] as usize, c);
        }
    }
    for (i, p) in points.iter().enumerate() {
        assert_eq!(grid.cell_id_of(p), grid.cells[i] as usize);
        let c = grid.cell_coords(grid.cells[i] as usize);
        assert!((0..D).all(|k| c[k] < grid.dims()[k]));
    }
    let sorted_ids = grid.permute(&grid.cells);
    assert!(sorted_ids.windows(2).all(|w| w[0] <= w[1]));
}

/// All builders agree with brute force, exactly; grids of several cell sizes too.
/// The fluid's list records, for every row, the run of larger indices after the centre: the
/// same slice as the bisection of a list without the record, and exactly the row's entries
/// `j > i`.
fn check_upper(list: &NeighborList) {
    assert_eq!(list.upper_len.len(), list.len(), "one recorded run per row");
    let mut plain = list.clone();
    plain.upper_len.clear();
    for i in 0..list.len() {
        let (row, up) = (list.neighbors(i), list.upper(i));
        assert_eq!(
            up,
            plain.upper(i),
            "row {i}: recorded run against bisection"
        );
        assert_eq!(row[0] as usize, i, "row {i} starts with its centre");
        let larger: Vec<u32> = row.iter().copied().filter(|&j| j as usize > i).collect();
        assert_eq!(up, &larger[..], "row {i}: the run holds the larger indices");
    }
}

fn check_all<T: Real, const D: usize>(points: &[[T; D]], radius: T) {
    let n = points.len();
    let reference = NeighborList::brute_force(points, radius);
    check_shape(&reference, n);

    let cells = cell_list(points, radius).unwrap();
    assert_eq!(
        cells, reference,
        "cell_list differs from brute force (n = {n}, D = {D})"
    );

    // The fluid's list: the same rows once each is sorted, and the same bits on every build.
    let unsorted = cell_list_unsorted(points, radius).unwrap();
    assert_eq!(
        unsorted.offsets, reference.offsets,
        "cell_list_unsorted: row lengths"
    );
    let mut resorted = unsorted.clone();
    for w in resorted.offsets.windows(2) {
        resorted.indices[w[0]..w[1]].sort_unstable();
    }
    assert_eq!(
        resorted, reference,
        "cell_list_unsorted differs from brute force once sorted (n = {n}, D = {D})"
    );
    assert_eq!(cell_list_unsorted(points, radius).unwrap(), unsorted);
    check_upper(&unsorted);

    // Built into a list and buffers that held other builds (a larger radius: longer rows;
    // half the points: fewer rows), over their memory: the same list each time.
    let (mut bufs, mut into) = (ListBuffers::default(), NeighborList::default());
    cell_list_unsorted_into(points, radius * T::c(1.5), &mut bufs, &mut into).unwrap();
    cell_list_unsorted_into(points, radius, &mut bufs, &mut into).unwrap();
    assert_eq!(
        into, unsorted,
        "cell_list_unsorted_into after a larger radius"
    );
    let half = &points[..n / 2];
    cell_list_unsorted_into(half, radius, &mut bufs, &mut into).unwrap();
    assert_eq!(
        into,
        cell_list_unsorted(half, radius).unwrap(),
        "cell_list_unsorted_into on half the points"
    );
    cell_list_unsorted_into(points, radius, &mut bufs, &mut into).unwrap();
    assert_eq!(into, unsorted, "cell_list_unsorted_into after fewer points");
    assert_eq!(
        into.upper_len, unsorted.upper_len,
        "cell_list_unsorted_into after fewer points: the recorded upper runs"
    );

    let kd = kd_tree_list(points, radius).unwrap();
    assert_eq!(
        kd, reference,
        "kd_tree_list differs from brute force (n = {n}, D = {D})"
    );

    for factor in [1.0, 1.7, 0.5, 0.3] {
        let grid = match CellGrid::new(points, radius * T::c(factor)) {
            Ok(grid) => grid,
            // Small cells over a sparse, large box.
            Err(NeighborError::TooManyCells(_)) if factor < 1.0 => continue,
            Err(e) => panic!("{e}"),
        };
        check_grid(&grid, points);
        let list = grid.neighbor_list(points, radius);
        assert_eq!(list, reference, "grid with cell {factor} × radius differs");
    }
}

fn uniform<T: Real, const D: usize>(
    rng: &mut ChaCha8Rng,
    n: usize,
    lo: f64,
    hi: f64,
) -> Vec<[T; D]> {
    (0..n)
        .map(|_| std::array::from_fn(|_| T::c(rng.random_range(lo..hi))))
        .collect()
}

/// A few tight clusters in a big box: most cells empty.
fn clustered<T: Real, const D: usize>(rng: &mut ChaCha8Rng, n: usize) -> Vec<[T; D]> {
    let centres: Vec<[f64; D]> = (0..4)
        .map(|_| std::array::from_fn(|_| rng.random_range(-10.0..10.0)))
        .collect();
    (0..n)
        .map(|i| {
            let c = centres[i % centres.len()];
            std::array::from_fn(|k| T::c(c[k] + rng.random_range(-0.3..0.3)))
        })
        .collect()
}

/// Copies of some points appended, and the whole shuffled.
fn with_duplicates<T: Real, const D: usize>(
    rng: &mut ChaCha8Rng,
    mut pts: Vec<[T; D]>,
) -> Vec<[T; D]> {
    let n = pts.len();
    for _ in 0..n / 2 {
        let p = pts[rng.random_range(0..n)];
        pts.push(p);
    }
    for i in (1..pts.len()).rev() {
        pts.swap(i, rng.random_range(0..=i));
    }
    pts
}

/// A lattice whose spacing is the radius: many pairs at distance ≈ radius, on cell faces.
fn lattice<T: Real, const D: usize>(m: usize, spacing: f64, offset: f64) -> Vec<[T; D]> {
    let total = m.pow(D as u32);
    (0..total)
        .map(|mut i| {
            std::array::from_fn(|_| {
                let c = i % m;
                i /= m;
                T::c(offset + c as f64 * spacing)
            })
        })
        .collect()
}

fn suite<T: Real, const D: usize>(seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let sizes: &[usize] = match D {
        1 => &[2, 17, 300],
        2 => &[3, 60, 500],
        _ => &[4, 80, 600],
    };
    for &n in sizes {
        // Radius so that the mean count is moderate.
        let radius = T::c(0.6 * (1.0 / n as f64).powf(1.0 / D as f64) * 3.0);
        let pts = uniform::<T, D>(&mut rng, n, 0.0, 1.0);
        check_all(&pts, radius);
        let pts = uniform::<T, D>(&mut rng, n, -3.0, 2.0);
        check_all(&pts, T::c(0.4));
        check_all(&with_duplicates(&mut rng, pts), T::c(0.4));
        check_all(&clustered::<T, D>(&mut rng, n), T::c(0.1));
        // Far from the origin: large rounding of coordinates and distances.
        let pts = uniform::<T, D>(&mut rng, n, 1000.0, 1001.0);
        check_all(&pts, T::c(0.2));
        // A huge radius: everything neighbours everything.
        check_all(&uniform::<T, D>(&mut rng, n.min(100), 0.0, 1.0), T::c(10.0));
    }
    for (m, spacing, offset) in [(7, 0.1, 0.0), (6, 0.3, -0.95), (5, 0.01, 1000.0)] {
        let pts = lattice::<T, D>(m, spacing, offset);
        check_all(&pts, T::c(spacing));
        check_all(&pts, T::c(spacing * 2.0));
        check_all(&with_duplicates(&mut rng, pts), T::c(spacing));
    }
}

#[test]
fn equal_to_brute_force_1d() {
    for seed in 0..3 {
        suite::<f64, 1>(seed);
        suite::<f32, 1>(100 + seed);
    }
}

#[test]
fn equal_to_brute_force_2d() {
    for seed in 0..3 {
        suite::<f64, 2>(seed);
        suite::<f32, 2>(100 + seed);
    }
}

#[test]
fn equal_to_brute_force_3d() {
    for seed in 0..3 {
        suite::<f64, 3>(seed);
        suite::<f32, 3>(100 + seed);
    }
}

#[test]
fn degenerate_clouds() {
    // Empty.
    let empty: Vec<[f64; 2]> = Vec::new();
    for list in [
        cell_list(&empty, 0.1).unwrap(),
        kd_tree_list(&empty, 0.1).unwrap(),
        NeighborList::brute_force(&empty, 0.1),
    ] {
        assert_eq!(list.offsets, vec![0]);
        assert!(list.is_empty());
        assert_eq!(list.n_pairs(), 0);
        assert_eq!(list.mean_neighbors(), 0.0);
        assert_eq!(list.max_neighbors(), 0);
    }
    let grid = CellGrid::new(&empty, 0.1).unwrap();
    assert!(grid.is_empty());
    assert_eq!(grid.n_cells(), 1);

    // A single point.
    check_all(&[[0.5f64, -2.0, 7.0]], 0.1);
    check_all(&[[3.0f32]], 1e-3);
    let single = cell_list(&[[1.0f64, 1.0]], 0.5).unwrap();
    assert_eq!(single.neighbors(0), &[0]);
    assert_eq!(single.mean_neighbors(), 1.0);

    // All points identical: one cell, everybody neighbours everybody.
    let same = vec![[0.25f64, 0.75]; 77];
    check_all(&same, 0.01);
    let list = cell_list(&same, 0.01).unwrap();
    assert_eq!(list.max_neighbors(), 77);
    assert_eq!(list.n_pairs(), 77 * 77);
    let same3 = vec![[1.5f32, -0.5, 2.0]; 40];
    check_all(&same3, 0.2);
    let grid = CellGrid::new(&same3, 0.2).unwrap();
    assert_eq!(grid.n_cells(), 1);

    // All points in one cell, but distinct.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let pts = uniform::<f64, 2>(&mut rng, 50, 0.0, 0.01);
    let grid = CellGrid::new(&pts, 0.5).unwrap();
    assert_eq!(grid.n_cells(), 1);
    check_all(&pts, 0.005);
    check_all(&pts, 0.5);

    // Two far-apart points: empty cells in between.
    check_all(&[[0.0f64, 0.0], [100.0, 50.0]], 1.0);
    check_all(&[[0.0f64, 0.0], [1.0, 0.0], [0.0, 0.5]], 1.0);
}

#[test]
fn statistics() {
    let pts: Vec<[f64; 1]> = (0..10).map(|i| [i as f64]).collect();
    let list = cell_list(&pts, 1.5).unwrap();
    assert_eq!(list.neighbors(0), &[0, 1]);
    assert_eq!(list.neighbors(5), &[4, 5, 6]);
    assert_eq!(list.n_pairs(), 2 + 8 * 3 + 2);
    assert_eq!(list.max_neighbors(), 3);
    assert!((list.mean_neighbors() - 2.8).abs() < 1e-12);
    // Strict inequality: spacing 1, radius 1 gives only the point itself.
    let list = cell_list(&pts, 1.0).unwrap();
    assert_eq!(list.n_pairs(), 10);
}

#[test]
fn non_finite_coordinates_are_reported() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut pts = uniform::<f64, 3>(&mut rng, 40, 0.0, 1.0);
    pts[17][1] = f64::NAN;
    pts[29][0] = f64::NAN;
    let expected = NeighborError::NonFiniteCoordinate { index: 17, axis: 1 };
    assert_eq!(cell_list(&pts, 0.2).unwrap_err(), expected);
    assert_eq!(kd_tree_list(&pts, 0.2).unwrap_err(), expected);
    assert_eq!(CellGrid::new(&pts, 0.2).unwrap_err(), expected);
    let message = cell_list(&pts, 0.2).unwrap_err().to_string();
    assert!(message.contains("17"), "{message}");

    let mut pts = uniform::<f32, 2>(&mut rng, 10, 0.0, 1.0);
    pts[0][0] = f32::INFINITY;
    let expected = NeighborError::NonFiniteCoordinate { index: 0, axis: 0 };
    assert_eq!(cell_list(&pts, 0.2).unwrap_err(), expected);
    assert_eq!(kd_tree_list(&pts, 0.2).unwrap_err(), expected);

    let pts = vec![[f32::NAN]];
    assert!(matches!(
        cell_list(&pts, 0.2),
        Err(NeighborError::NonFiniteCoordinate { index: 0, axis: 0 })
    ));
}

#[test]
fn invalid_parameters_are_reported() {
    let pts = vec![[0.0f64, 0.0], [1.0, 1.0]];
    for r in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-200] {
        assert!(matches!(
            cell_list(&pts, r),
            Err(NeighborError::InvalidRadius(_))
        ));
        assert!(matches!(
            kd_tree_list(&pts, r),
            Err(NeighborError::InvalidRadius(_))
        ));
    }
    for h in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            CellGrid::new(&pts, h),
            Err(NeighborError::InvalidCellSize(_))
        ));
    }
    // A tiny cell over a huge box.
    let far = vec![[0.0f64, 0.0, 0.0], [1e6, 1e6, 1e6]];
    assert!(matches!(
        CellGrid::new(&far, 1e-3),
        Err(NeighborError::TooManyCells(_))
    ));
    // The kd-tree copes.
    assert_eq!(kd_tree_list(&far, 1e-3).unwrap().n_pairs(), 2);
}

#[test]
#[should_panic]
fn neighbor_list_checks_the_point_count() {
    let pts = vec![[0.0f64, 0.0], [1.0, 1.0]];
    let grid = CellGrid::new(&pts, 0.5).unwrap();
    let _ = grid.neighbor_list(&pts[..1], 0.5);
}

/// The lattice of the speed target, jittered, in both precisions, and reordered by cell.
#[test]
fn jittered_lattice_and_reordering() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (nx, ny, dp) = (60, 40, 0.0125);
    let pts: Vec<[f64; 2]> = (0..nx * ny)
        .map(|i| {
            let (ix, iy) = (i % nx, i / nx);
            [
                (ix as f64 + 0.5 + rng.random_range(-0.2..0.2)) * dp,
                (iy as f64 + 0.5 + rng.random_range(-0.2..0.2)) * dp,
            ]
        })
        .collect();
    check_all(&pts, 0.04);
    let list = cell_list(&pts, 0.04).unwrap();
    assert!(list.mean_neighbors() > 25.0 && list.mean_neighbors() < 33.0);

    let pts32: Vec<[f32; 2]> = pts.iter().map(|p| [p[0] as f32, p[1] as f32]).collect();
    check_all(&pts32, 0.04f32);

    // Reordered by cell, the neighbour sets are the permuted ones.
    let grid = CellGrid::new(&pts, 0.04).unwrap();
    let sorted = grid.permute(&pts);
    let sorted_list = cell_list(&sorted, 0.04).unwrap();
    let mut rank = vec![0u32; pts.len()];
    for (k, &i) in grid.order.iter().enumerate() {
        rank[i as usize] = k as u32;
    }
    for (k, &i) in grid.order.iter().enumerate() {
        let mut mapped: Vec<u32> = list
            .neighbors(i as usize)
            .iter()
            .map(|&j| rank[j as usize])
            .collect();
        mapped.sort_unstable();
        assert_eq!(sorted_list.neighbors(k), &mapped[..]);
    }
    // Sorted particles have non-decreasing cells when the grid is rebuilt.
    let regrid = CellGrid::new(&sorted, 0.04).unwrap();
    assert!(regrid.cells.windows(2).all(|w| w[0] <= w[1]));
}

/// Particles already in cell order take the path without transposition.
#[test]
fn particles_in_cell_order() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for h in [0.05, 0.1, 0.03] {
        let pts = uniform::<f64, 2>(&mut rng, 1500, 0.0, 1.0);
        let sorted = CellGrid::new(&pts, h).unwrap().permute(&pts);
        let grid = CellGrid::new(&sorted, h).unwrap();
        assert!(grid.order.iter().enumerate().all(|(k, &i)| k == i as usize));
        let reference = NeighborList::brute_force(&sorted, 0.05);
        assert_eq!(grid.neighbor_list(&sorted, 0.05), reference);
        assert_eq!(cell_list(&sorted, 0.05).unwrap(), reference);
    }
    let pts = uniform::<f32, 3>(&mut rng, 800, -1.0, 1.0);
    let sorted = CellGrid::new(&pts, 0.2f32).unwrap().permute(&pts);
    let grid = CellGrid::new(&sorted, 0.2f32).unwrap();
    assert_eq!(
        grid.neighbor_list(&sorted, 0.2),
        NeighborList::brute_force(&sorted, 0.2)
    );
}

/// Large clouds (the parallel transposition), on a pool of several threads: the cell grid and
/// the kd-tree agree, and a sample of rows matches a direct scan.
#[test]
fn large_clouds_in_parallel() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    pool.install(|| {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let n = 80_000;
        let pts = uniform::<f64, 2>(&mut rng, n, 0.0, 1.0);
        let radius = 0.006;
        let cells = cell_list(&pts, radius).unwrap();
        let kd = kd_tree_list(&pts, radius).unwrap();
        check_shape(&cells, n);
        assert_eq!(cells, kd);
        let grid = CellGrid::new(&pts, radius).unwrap();
        assert_eq!(grid.neighbor_list(&pts, radius), cells);
        for i in (0..n).step_by(997) {
            let direct: Vec<u32> = (0..n as u32)
                .filter(|&j| mlsph::real::dist2(&pts[i], &pts[j as usize]) < radius * radius)
                .collect();
            assert_eq!(cells.neighbors(i), &direct[..]);
        }

        let pts = uniform::<f32, 3>(&mut rng, 70_000, 0.0, 1.0);
        let cells = cell_list(&pts, 0.03f32).unwrap();
        assert_eq!(cells, kd_tree_list(&pts, 0.03f32).unwrap());
        check_shape(&cells, pts.len());
    });
}

/// A build into a list that fails (a NaN coordinate) names the particle and leaves the list as
/// it was.
#[test]
fn unsorted_into_keeps_the_list_on_error() {
    let pts: Vec<[f64; 2]> = (0..50)
        .map(|k| [k as f64 * 0.1, (k % 7) as f64 * 0.1])
        .collect();
    let (mut bufs, mut list) = (ListBuffers::default(), NeighborList::default());
    cell_list_unsorted_into(&pts, 0.25, &mut bufs, &mut list).unwrap();
    let before = list.clone();
    let mut bad = pts.clone();
    bad[17][1] = f64::NAN;
    let err = cell_list_unsorted_into(&bad, 0.25, &mut bufs, &mut list).unwrap_err();
    assert!(
        matches!(err, NeighborError::NonFiniteCoordinate { index: 17, .. }),
        "{err:?}"
    );
    assert_eq!(list, before);
}

/// `within` keeps exactly the entries of a smaller radius, in order: the brute-force list of
/// that radius, from a sorted list and from an unsorted one (whose rows start with the
/// centre, and whose `upper` must still find its run).
#[test]
fn within_equals_the_list_of_the_smaller_radius() {
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let pts: Vec<[f64; 2]> = uniform(&mut rng, 2000, 0.0, 1.0);
    let big = cell_list(&pts, 0.08).unwrap();
    for r in [0.08, 0.056, 0.03, 1e-9] {
        let small = big.within(&pts, r);
        assert_eq!(small, NeighborList::brute_force(&pts, r), "radius {r}");
        check_shape(&small, pts.len());
    }
    let unsorted = cell_list_unsorted(&pts, 0.08).unwrap();
    let small = unsorted.within(&pts, 0.05);
    assert!(small.upper_len.is_empty());
    let sorted = NeighborList::brute_force(&pts, 0.05);
    for i in 0..pts.len() {
        let mut row = small.neighbors(i).to_vec();
        row.sort_unstable();
        assert_eq!(row, sorted.neighbors(i), "row {i}");
        let upper: Vec<u32> = sorted
            .neighbors(i)
            .iter()
            .copied()
            .filter(|&j| j as usize > i)
            .collect();
        let mut got = small.upper(i).to_vec();
        got.sort_unstable();
        assert_eq!(got, upper, "upper of row {i}");
    }
}
