//! The cell sort (`cells_count.wgsl`, `cells_scan.wgsl`, `cells_scatter.wgsl`): the cell of each
//! particle and its rank in the cell, the multi-level exclusive scan of the counts (cell
//! starts), the scatter into cell order and the sort of each cell's slice by id.

use super::{Eval, Module, dispatch};
use crate::fluid::params::Method;
use crate::gpu::buffers::{Buffers, init, zeroed};
use crate::gpu::layout::ScanLevel;
use crate::gpu::shaders::{Shader, WORKGROUP_SIZE};

bindings! {
    /// The buffers of `cells_count.wgsl`, in binding order.
    pub struct CountBuffers {
        /// The run's constants.
        params: Uniform,
        /// The run state (`idle`).
        control: Read,
        /// The particles to sort (state or prediction).
        parts: Read,
        /// Counts per cell (atomic).
        cell_count: Write,
        /// The cell of each particle.
        pcell: Write,
        /// Its rank in the cell.
        prank: Write,
    }
}

bindings! {
    /// The buffers of `cells_scan.wgsl` (one level of the scan), in binding order.
    pub struct ScanBuffers {
        /// The level's length ([`ScanLevel`]).
        level: Uniform,
        /// The values scanned in place.
        data: Write,
        /// The block sums (the next level's data).
        sums: Write,
    }
}

bindings! {
    /// The buffers of `cells_scatter.wgsl`, in binding order.
    pub struct ScatterBuffers {
        /// The run's constants.
        params: Uniform,
        /// The run state (`idle`).
        control: Read,
        /// The particles to sort (state or prediction).
        parts: Read,
        /// The cell starts.
        cell_start: Read,
        /// The cell of each particle.
        pcell: Read,
        /// Its rank in the cell.
        prank: Read,
        /// The particles in cell order.
        sorted: Write,
        /// Their ids.
        sorted_id: Write,
    }
}

/// The cell-sort pipelines and bind groups of a run.
pub(crate) struct Cells {
    clear: wgpu::ComputePipeline,
    count: wgpu::ComputePipeline,
    scan_block: wgpu::ComputePipeline,
    scan_add: wgpu::ComputePipeline,
    scatter: wgpu::ComputePipeline,
    sort_cells: wgpu::ComputePipeline,
    /// Per [`Eval`]: the state or the prediction.
    count_groups: [wgpu::BindGroup; 2],
    scatter_groups: [wgpu::BindGroup; 2],
    /// One bind group per scan level, with the level's length.
    scan_levels: Vec<(wgpu::BindGroup, u32)>,
    n_cells: u32,
    n: u32,
}

impl Cells {
    /// Compiles the three shaders and binds them to `b` (`n_cells` cells, `n` particles).
    pub fn new(device: &wgpu::Device, method: Method, b: &Buffers, n_cells: u32, n: u32) -> Self {
        let m_count = Module::new(device, Shader::CellsCount, method);
        let m_scan = Module::new(device, Shader::CellsScan, method);
        let m_scatter = Module::new(device, Shader::CellsScatter, method);

        // Scan levels: level 0 scans the cell counts, level l + 1 the block sums of level l.
        let mut scan_levels = vec![];
        let mut data = b.cells.clone();
        let mut len = n_cells + 1;
        loop {
            let blocks = len.div_ceil(WORKGROUP_SIZE);
            let sums = zeroed(device, "scan sums", blocks as u64 * 4);
            let level = init(
                device,
                "scan level",
                bytemuck::bytes_of(&ScanLevel { len, pad: [0; 3] }),
                wgpu::BufferUsages::UNIFORM,
            );
            let group = m_scan.bind(
                device,
                ScanBuffers {
                    level: &level,
                    data: &data,
                    sums: &sums,
                }
                .buffers(),
            );
            scan_levels.push((group, len));
            if blocks <= 1 {
                break;
            }
            data = sums;
            len = blocks;
        }

        let count_groups = [&b.state, &b.pred].map(|parts| {
            m_count.bind(
                device,
                CountBuffers {
                    params: &b.params,
                    control: &b.control,
                    parts,
                    cell_count: &b.cells,
                    pcell: &b.pcell,
                    prank: &b.prank,
                }
                .buffers(),
            )
        });
        let scatter_groups = [&b.state, &b.pred].map(|parts| {
            m_scatter.bind(
                device,
                ScatterBuffers {
                    params: &b.params,
                    control: &b.control,
                    parts,
                    cell_start: &b.cells,
                    pcell: &b.pcell,
                    prank: &b.prank,
                    sorted: &b.sorted,
                    sorted_id: &b.sorted_id,
                }
                .buffers(),
            )
        });
        Cells {
            clear: m_count.pipeline(device, "clear"),
            count: m_count.pipeline(device, "count"),
            scan_block: m_scan.pipeline(device, "scan_block"),
            scan_add: m_scan.pipeline(device, "scan_add"),
            scatter: m_scatter.pipeline(device, "scatter"),
            sort_cells: m_scatter.pipeline(device, "sort_cells"),
            count_groups,
            scatter_groups,
            scan_levels,
            n_cells,
            n,
        }
    }

    /// The cell sort of the state or the prediction.
    pub fn encode(&self, pass: &mut wgpu::ComputePass, eval: Eval) {
        let k = eval as usize;
        dispatch(pass, &self.clear, &self.count_groups[k], self.n_cells + 1);
        dispatch(pass, &self.count, &self.count_groups[k], self.n);
        for (bg, len) in &self.scan_levels {
            dispatch(pass, &self.scan_block, bg, *len);
        }
        for (bg, len) in self.scan_levels.iter().rev().skip(1) {
            dispatch(pass, &self.scan_add, bg, *len);
        }
        dispatch(pass, &self.scatter, &self.scatter_groups[k], self.n);
        dispatch(
            pass,
            &self.sort_cells,
            &self.scatter_groups[k],
            self.n_cells,
        );
    }
}
