//! The GPU's shaders against the host, without a device: the naga-parsed WGSL structs, constants
//! and bindings equal the host's `#[repr(C)]` mirrors, generated header and binding tables, and
//! every shader validates.

use mlsph::fluid::{DensityDiffusion, Method, Params};
use mlsph::gpu::layout::{host_layouts, wgsl_layouts};
use mlsph::gpu::pipelines::{Access, bindings};
use mlsph::gpu::shaders::{
    CELLS_COUNT, CELLS_SCAN, CELLS_SCATTER, COMMON, FORCES, INTEGRATE, MLS, PROBE, Shader,
    WORKGROUP_SIZE, header_constants, source,
};
use mlsph::gpu::shared::{self, Value, diffusion, error, flag, red};
use mlsph::gpu::sim::PROBE_MAX_NB;
use mlsph::kernel::{Kernel, WendlandC2};
use mlsph::solve::SolverKind;
#[test]
fn host_and_wgsl_struct_layouts_match() {
    let mut wgsl = wgsl_layouts(&source(Shader::Forces, Method::Sph)).unwrap();
    wgsl.extend(wgsl_layouts(&source(Shader::CellsScan, Method::Sph)).unwrap());
    for host in host_layouts() {
        let w = wgsl
            .iter()
            .find(|w| w.name == host.name)
            .unwrap_or_else(|| panic!("struct {} not in the WGSL sources", host.name));
        assert_eq!(w.size, host.size, "size of {}", host.name);
        if host.name == "ScanLevel" {
            // The host packs the three pads into one array.
            assert_eq!(w.fields[0].1, 0);
            assert_eq!(w.fields[1].1, host.fields[1].1);
            continue;
        }
        assert_eq!(w.fields, host.fields, "fields and offsets of {}", host.name);
    }
    assert_eq!(host_layouts().len(), 5);
}

#[test]
fn every_shader_validates() {
    for m in Method::ALL {
        for s in [
            Shader::CellsCount,
            Shader::CellsScan,
            Shader::CellsScatter,
            Shader::Forces,
            Shader::Integrate,
            Shader::Probe,
        ] {
            let src = source(s, m);
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{s:?}: {}", e.emit_to_string(&src)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::empty(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{s:?} ({}): {e:?}", m.name()));
        }
    }
}

/// The named constants of a parsed module with a `u32` or `f32` literal value.
fn wgsl_constants(module: &naga::Module) -> Vec<(String, Value)> {
    module
        .constants
        .iter()
        .filter_map(|(_, c)| {
            let v = match module.global_expressions[c.init] {
                naga::Expression::Literal(naga::Literal::U32(v)) => Value::U32(v),
                naga::Expression::Literal(naga::Literal::F32(v)) => Value::F32(v),
                _ => return None,
            };
            Some((c.name.clone()?, v))
        })
        .collect()
}

/// The length of the fixed-size array global `name` of a parsed module.
fn wgsl_array_len(module: &naga::Module, name: &str) -> Option<u32> {
    let (_, var) = module
        .global_variables
        .iter()
        .find(|(_, v)| v.name.as_deref() == Some(name))?;
    match module.types[var.ty].inner {
        naga::TypeInner::Array {
            size: naga::ArraySize::Constant(n),
            ..
        } => Some(n.get()),
        _ => None,
    }
}

#[test]
fn the_generated_header_holds_the_host_values_in_every_shader() {
    for m in Method::ALL {
        for s in Shader::ALL {
            let src = source(s, m);
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{s:?}: {}", e.emit_to_string(&src)));
            let wgsl = wgsl_constants(&module);
            let get = |name: &str| {
                let found: Vec<Value> = wgsl
                    .iter()
                    .filter(|(n, _)| n == name)
                    .map(|(_, v)| *v)
                    .collect();
                assert_eq!(found.len(), 1, "{s:?} ({}): const {name}", m.name());
                found[0]
            };
            // Every generated constant, with the Rust value (f32 compared bit for bit).
            let header = header_constants(m);
            for &(name, v) in &header {
                match (v, get(name)) {
                    (Value::U32(a), Value::U32(b)) => assert_eq!(a, b, "{s:?}: {name}"),
                    (Value::F32(a), Value::F32(b)) => {
                        assert_eq!(
                            a.to_bits(),
                            b.to_bits(),
                            "{s:?}: {name} = {b:e}, host {a:e}"
                        )
                    }
                    (a, b) => panic!("{s:?}: {name} is {b:?} in WGSL, {a:?} on the host"),
                }
            }
            // The slots and codes the host reads, by their Rust names.
            let host_slots = [
                ("FLAG_ERRORS", flag::ERRORS),
                ("FLAG_CODE", flag::CODE),
                ("FLAG_PARTICLE", flag::PARTICLE),
                ("FLAG_STEP", flag::STEP),
                ("FLAG_X", flag::X),
                ("FLAG_Y", flag::Y),
                ("FLAG_PIVOT_VALUE", flag::PIVOT_VALUE),
                ("FLAG_PIVOT", flag::PIVOT),
                ("FLAG_NEIGHBORS", flag::NEIGHBORS),
                ("FLAG_FALLBACKS", flag::FALLBACKS),
                ("FLAG_SPH", flag::SPH),
                ("FLAG_SLOTS", flag::SLOTS),
                ("ERROR_SINGULAR", error::SINGULAR),
                ("ERROR_POSITION", error::POSITION),
                ("ERROR_VELOCITY", error::VELOCITY),
                ("ERROR_DENSITY", error::DENSITY),
                ("ERROR_LEFT_BOX", error::LEFT_BOX),
                ("ERROR_DT", error::DT),
                ("ERROR_NONFINITE_MATRIX", error::NONFINITE_MATRIX),
                ("RED_ACC", red::ACC),
                ("RED_MU", red::MU),
                ("RED_NU", red::NU),
                ("RED_SOUND", red::SOUND),
                ("RED_SLOTS", red::SLOTS),
                ("PROBE_MAX_NB", PROBE_MAX_NB as u32),
                ("WG", WORKGROUP_SIZE),
                ("METHOD", shared::method_code(m)),
            ];
            for (name, v) in host_slots {
                assert_eq!(get(name), Value::U32(v), "{s:?}: {name}");
            }
            // The uniform's codes, from the host's encoders.
            for (name, v) in [
                ("METHOD_SPH", shared::method_code(Method::Sph)),
                ("METHOD_MLS_CORR", shared::method_code(Method::MlsCorr)),
                ("METHOD_MLS", shared::method_code(Method::Mls)),
                ("SOLVER_LDLT", shared::solver_code(SolverKind::Ldlt)),
                ("SOLVER_JACOBI", shared::solver_code(SolverKind::Jacobi)),
                ("SOLVER_AUTO", shared::solver_code(SolverKind::Auto)),
            ] {
                assert_eq!(get(name), Value::U32(v), "{s:?}: {name}");
            }
            // The f32 constants: the Rust definitions, and the same f32 as the literals the WGSL
            // carried before the header was generated.
            assert_eq!(get("SIGMA2"), Value::F32(WendlandC2::sigma(2) as f32));
            assert_eq!(get("SIGMA2"), Value::F32(0.5570423008216338f64 as f32));
            assert_eq!(get("MORRIS_EPS"), Value::F32(mlsph::sph::MORRIS_EPS as f32));
            assert_eq!(get("MORRIS_EPS"), Value::F32(0.01f64 as f32));
            assert_eq!(get("F32_EPSILON"), Value::F32(f32::EPSILON));
            // The buffers sized by the header.
            for (buf, len) in [("flags", flag::SLOTS), ("red", red::SLOTS)] {
                if let Some(n) = wgsl_array_len(&module, buf) {
                    assert_eq!(n, len, "{s:?}: length of {buf}");
                }
            }
            // Nothing but the header defines them.
            assert_eq!(wgsl.iter().filter(|(n, _)| n == "FLAG_SLOTS").count(), 1);
            assert!(header.len() > 40);
        }
    }
    // No bare slot index into `flags` or `red` in the WGSL files, no retyped constant.
    for (k, part) in [
        COMMON,
        MLS,
        CELLS_COUNT,
        CELLS_SCAN,
        CELLS_SCATTER,
        FORCES,
        INTEGRATE,
        PROBE,
    ]
    .iter()
    .enumerate()
    {
        for buf in ["flags[", "red["] {
            for (at, _) in part.match_indices(buf) {
                let next = part[at + buf.len()..].chars().next().unwrap();
                assert!(
                    !next.is_ascii_digit(),
                    "part {k}: bare index {buf}{next}..."
                );
            }
        }
        for (name, _) in header_constants(Method::Sph) {
            assert!(
                !part.contains(&format!("const {name}:")),
                "part {k} defines {name}"
            );
        }
    }
    // The uniform's diffusion code, as the CPU decides it.
    let mut p = Params::default();
    p.numerics.density_diffusion = DensityDiffusion::Fourtakas;
    p.numerics.diffusion_delta = 0.1;
    assert_eq!(shared::diffusion_code(&p), diffusion::FOURTAKAS);
    let mut off = p.clone();
    off.numerics.diffusion_delta = 0.0;
    assert_eq!(shared::diffusion_code(&off), diffusion::NONE);
}

#[test]
fn the_host_binding_tables_are_the_wgsl_bindings() {
    for m in Method::ALL {
        for s in Shader::ALL {
            let src = source(s, m);
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{s:?}: {}", e.emit_to_string(&src)));
            let mut wgsl: Vec<(u32, String, Access)> = module
                .global_variables
                .iter()
                .filter_map(|(_, v)| {
                    let b = v.binding.as_ref()?;
                    assert_eq!(b.group, 0, "{s:?}: {:?}", v.name);
                    let access = match v.space {
                        naga::AddressSpace::Uniform => Access::Uniform,
                        naga::AddressSpace::Storage { access }
                            if access.contains(naga::StorageAccess::STORE) =>
                        {
                            Access::Write
                        }
                        naga::AddressSpace::Storage { .. } => Access::Read,
                        other => panic!("{s:?}: binding in {other:?}"),
                    };
                    Some((b.binding, v.name.clone().unwrap_or_default(), access))
                })
                .collect();
            wgsl.sort_by_key(|w| w.0);
            let host: Vec<(u32, String, Access)> = bindings(s)
                .iter()
                .enumerate()
                .map(|(k, b)| (k as u32, b.name.to_string(), b.access))
                .collect();
            assert_eq!(wgsl, host, "{s:?} ({}): bindings", m.name());
        }
    }
}
