//! The Rust/WGSL layout check (CPU only, no adapter needed): parses the flight shader
//! exactly as the host compiles it ([`SHADER_SOURCE`]) with naga, validates it, and checks
//! every shared struct's size and member offsets and every shared constant's value against
//! `src/layout.rs`. The lists below are themselves checked against the text of
//! `src/layout.rs`, so a constant or member added on one side only fails here too.

use std::collections::BTreeMap;
use std::mem::{offset_of, size_of};

use immunooptidrone::eval::gpu::{ENTRY_POINT, SHADER_SOURCE};
use immunooptidrone::layout::*;
use naga::{Expression, Literal, Module, ScalarKind, TypeInner};

fn module() -> Module {
    naga::front::wgsl::parse_str(SHADER_SOURCE).unwrap_or_else(|e| {
        panic!(
            "the flight shader does not parse:\n{}",
            e.emit_to_string(SHADER_SOURCE)
        )
    })
}

fn validate(m: &Module) -> naga::valid::ModuleInfo {
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(m)
    .unwrap_or_else(|e| {
        panic!(
            "the flight shader does not validate:\n{}",
            e.emit_to_string(SHADER_SOURCE)
        )
    })
}

/// The value of a constant expression of the module's global expressions.
fn eval(m: &Module, h: naga::Handle<Expression>) -> i64 {
    match &m.global_expressions[h] {
        Expression::Literal(Literal::U32(v)) => i64::from(*v),
        Expression::Literal(Literal::I32(v)) => i64::from(*v),
        Expression::Literal(Literal::AbstractInt(v)) => *v,
        Expression::Constant(c) => eval(m, m.constants[*c].init),
        other => panic!("constant expression not reduced to a literal: {other:?}"),
    }
}

/// `(name, is_signed, value)` of every WGSL constant.
fn wgsl_constants(m: &Module) -> BTreeMap<String, (bool, i64)> {
    m.constants
        .iter()
        .map(|(_, c)| {
            let name = c.name.clone().expect("named constant");
            let signed = match m.types[c.ty].inner {
                TypeInner::Scalar(s) => match s.kind {
                    ScalarKind::Sint => true,
                    ScalarKind::Uint => false,
                    k => panic!("constant {name} has kind {k:?}"),
                },
                ref t => panic!("constant {name} has type {t:?}"),
            };
            (name, (signed, eval(m, c.init)))
        })
        .collect()
}

/// Names of `pub const` items declared in `src/layout.rs`.
fn rust_constant_names() -> Vec<String> {
    include_str!("../src/layout.rs")
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub const "))
        .map(|l| l.split(':').next().unwrap().trim().to_string())
        .collect()
}

/// Field names of `pub struct name` in `src/layout.rs`, in order.
fn rust_fields(name: &str) -> Vec<String> {
    let text = include_str!("../src/layout.rs");
    let start = text
        .find(&format!("pub struct {name} {{"))
        .unwrap_or_else(|| panic!("no struct {name} in layout.rs"));
    let body = &text[start..];
    let body = &body[body.find('{').unwrap() + 1..body.find("\n}").unwrap()];
    body.lines()
        .filter_map(|l| l.trim().strip_prefix("pub "))
        .map(|l| l.split(':').next().unwrap().trim().to_string())
        .collect()
}

macro_rules! constants {
    ($($name:ident),* $(,)?) => {
        vec![$((
            stringify!($name),
            (std::any::type_name_of_val(&$name) == "i32", i64::from($name)),
        )),*]
    };
}

macro_rules! fields {
    ($ty:ty { $($field:ident),* $(,)? }) => {
        (stringify!($ty), size_of::<$ty>(), vec![$((stringify!($field), offset_of!($ty, $field))),*])
    };
}

#[test]
fn shader_parses_and_validates() {
    let m = module();
    validate(&m);
    assert!(
        m.entry_points.iter().any(|e| e.name == ENTRY_POINT
            && e.stage == naga::ShaderStage::Compute
            && e.workgroup_size == [WORKGROUP_SIZE, 1, 1]),
        "no compute entry point {ENTRY_POINT} with @workgroup_size({WORKGROUP_SIZE})"
    );
}

#[test]
fn every_constant_matches_layout_rs() {
    let rust = constants![
        ARITY,
        OP_L,
        OP_F,
        OP_K,
        OP_A,
        OP_B,
        OP_C,
        OP_D,
        OP_E,
        OP_GT,
        OP_H,
        OP_IT,
        OP_J,
        OP_X,
        NUM_SENSORS,
        OP_I,
        OP_G,
        OP_FIRST_FUNCTION,
        DRONE_HEADER_WORDS,
        DRONE_RECORDS_MASK,
        DRONE_PART_SHIFT,
        REG_CONSTANTS,
        MAX_REGS,
        MAX_HEAD,
        MAX_GENE_LEN,
        MAX_CONST_MILLI,
        RECORD_FNS_SHIFT,
        RECORD_CONSTS_SHIFT,
        RECORD_SITES_SHIFT,
        RECORD_COUNT_MASK,
        FN_ARG_A_SHIFT,
        FN_ARG_B_SHIFT,
        FN_ARG_TRUE_SHIFT,
        FN_ARG_FALSE_SHIFT,
        FN_ARG_MASK,
        PATH_NARROW_FNS,
        PATH_TRUE_SHIFT,
        PATH_FALSE_SHIFT,
        PATH_HALF_MASK,
        SITE_BITS,
        SITE_MASK,
        SITE_OP_SHIFT,
        SITE_OP_MASK,
        SITE_FN_SHIFT,
        SITE_FN_MASK,
        SITE_WANT_SHIFT,
        SITE_WANT_MASK,
        MILLI,
        HEADING_STEPS,
        TRIG_SHIFT,
        ATAN_STEPS,
        TABLE_COS,
        TABLE_SIN,
        TABLE_ATAN,
        TABLES_LEN,
        SENSOR_UNIT_MM,
        MAX_SENSOR_RANGE_MM,
        END_NONE,
        END_LIFESPAN,
        END_POWER,
        END_DESTROYED,
        END_TARGET,
        END_DOMAIN,
        GOAL_TARGET,
        GOAL_HIGHEST,
        GOAL_LOWEST,
        WORKGROUP_SIZE,
    ];
    // The list above names every constant of layout.rs.
    let mut listed: Vec<&str> = rust.iter().map(|(n, _)| *n).collect();
    let mut declared = rust_constant_names();
    listed.sort_unstable();
    declared.sort_unstable();
    assert_eq!(
        listed, declared,
        "this test's list and src/layout.rs differ"
    );

    let wgsl = wgsl_constants(&module());
    for (name, (signed, value)) in &rust {
        let Some(&(wsigned, wvalue)) = wgsl.get(*name) else {
            panic!("the shader does not declare {name}");
        };
        assert_eq!(wvalue, *value, "{name}: WGSL {wvalue}, Rust {value}");
        assert_eq!(
            wsigned,
            *signed,
            "{name}: WGSL {} but Rust {}",
            if wsigned { "i32" } else { "u32" },
            if *signed { "i32" } else { "u32" }
        );
    }
    // And the shader declares no shared-looking constant the Rust side lacks.
    for name in wgsl.keys() {
        assert!(
            rust.iter().any(|(n, _)| n == name),
            "the shader declares {name}, which src/layout.rs does not"
        );
    }
}

#[test]
fn every_struct_matches_layout_rs() {
    let structs = [
        fields!(FlightParams {
            grid_w,
            grid_h,
            cell_x,
            cell_y,
            domain_x,
            domain_y,
            domain_z_min,
            domain_z_max,
            lifespan,
            start_x,
            start_y,
            start_z,
            start_heading,
            v_max,
            accel_step,
            turn_step,
            ascent_step,
            ascent_max,
            power_start,
            power_idle,
            power_per_speed,
            power_per_climb,
            constraints,
            damage_base,
            damage_per_speed,
            heat_present,
            heat_x,
            heat_y,
            heat_z,
            heat_range,
            move_present,
            move_cx,
            move_cy,
            move_radius,
            move_speed,
            move_phase,
            move_height,
            move_range,
            goal,
            reach,
        }),
        fields!(BatchParams {
            n_drones,
            n_genes,
            interleave,
            groups_x,
        }),
        fields!(DroneResult {
            x,
            y,
            z,
            heading,
            velocity,
            ascent,
            power,
            integrity,
            cycles,
            end,
        }),
    ];
    let m = module();
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(m.to_ctx()).expect("layout");
    for (name, size, members) in &structs {
        let listed: Vec<&str> = members.iter().map(|(f, _)| *f).collect();
        assert_eq!(
            listed,
            rust_fields(name),
            "this test's list of {name} and src/layout.rs differ"
        );
        let (handle, ty) = m
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(*name))
            .unwrap_or_else(|| panic!("the shader declares no struct {name}"));
        let TypeInner::Struct {
            members: wmembers,
            span,
        } = &ty.inner
        else {
            panic!("{name} is not a struct in the shader");
        };
        assert_eq!(*span as usize, *size, "size of {name}");
        assert_eq!(
            layouter[handle].size as usize, *size,
            "layout size of {name}"
        );
        assert_eq!(
            wmembers.len(),
            members.len(),
            "{name}: WGSL has {} members, Rust {}",
            wmembers.len(),
            members.len()
        );
        for (w, (field, offset)) in wmembers.iter().zip(members) {
            assert_eq!(w.name.as_deref(), Some(*field), "member order of {name}");
            assert_eq!(w.offset as usize, *offset, "offset of {name}.{field}");
            let wsize = layouter[w.ty].size as usize;
            assert_eq!(
                wsize, 4,
                "{name}.{field} is not a 32-bit scalar in the shader"
            );
        }
    }
    // The results array's stride is the Rust struct's size.
    let results = m
        .global_variables
        .iter()
        .find(|(_, g)| g.name.as_deref() == Some("results"))
        .expect("results binding")
        .1;
    let TypeInner::Array { stride, .. } = m.types[results.ty].inner else {
        panic!("results is not an array");
    };
    assert_eq!(stride as usize, size_of::<DroneResult>());
}

#[test]
fn bindings_match_the_host_layout() {
    use naga::AddressSpace as S;
    let m = module();
    let mut got: Vec<(u32, u32, String, String)> = m
        .global_variables
        .iter()
        .filter_map(|(_, g)| {
            let b = g.binding.as_ref()?;
            let space = match g.space {
                S::Uniform => "uniform".to_string(),
                S::Storage { access } if access.contains(naga::StorageAccess::STORE) => {
                    "storage read_write".into()
                }
                S::Storage { .. } => "storage read".into(),
                S::Handle => match m.types[g.ty].inner {
                    TypeInner::Image {
                        dim: naga::ImageDimension::D2,
                        arrayed: false,
                        class:
                            naga::ImageClass::Sampled {
                                kind: ScalarKind::Sint,
                                multi: false,
                            },
                    } => "texture_2d<i32>".into(),
                    ref t => panic!("unexpected handle type {t:?}"),
                },
                s => panic!("unexpected address space {s:?}"),
            };
            Some((b.group, b.binding, g.name.clone().unwrap(), space))
        })
        .collect();
    got.sort();
    // Group 0: the flight's resources; groups 1 and 2: the queue of drones still flying
    // between slices, and the queued dispatch's arguments (`fly.wgsl`).
    let want = [
        (0, 0, "part_params", "storage read"),
        (0, 1, "batch", "uniform"),
        (0, 2, "tables", "storage read"),
        (0, 3, "heights", "texture_2d<i32>"),
        (0, 4, "programs", "storage read"),
        (0, 5, "results", "storage read_write"),
        (1, 0, "queue", "storage read_write"),
        (1, 1, "slice", "storage read_write"),
        (2, 0, "slice_args", "storage read_write"),
    ];
    let want: Vec<(u32, u32, String, String)> = want
        .iter()
        .map(|(g, b, n, s)| (*g, *b, n.to_string(), s.to_string()))
        .collect();
    assert_eq!(got, want);
}

#[test]
fn the_shader_uses_no_floats_and_no_transcendentals() {
    use naga::MathFunction as F;
    let m = module();
    for (_, t) in m.types.iter() {
        let float = match &t.inner {
            TypeInner::Scalar(s) | TypeInner::Vector { scalar: s, .. } => {
                s.kind == ScalarKind::Float
            }
            TypeInner::Matrix { .. } => true,
            _ => false,
        };
        assert!(!float, "the shader uses a float type: {:?}", t.inner);
    }
    let allowed = [F::Abs, F::Min, F::Max, F::Clamp];
    for (_, f) in m.functions.iter() {
        check_expressions(&f.expressions, &allowed, f.name.as_deref().unwrap_or("?"));
    }
    for e in &m.entry_points {
        check_expressions(&e.function.expressions, &allowed, &e.name);
    }
    check_expressions(&m.global_expressions, &allowed, "module scope");
}

fn check_expressions(exprs: &naga::Arena<Expression>, allowed: &[naga::MathFunction], name: &str) {
    for (_, e) in exprs.iter() {
        match e {
            Expression::Math { fun, .. } => {
                assert!(allowed.contains(fun), "{name} uses {fun:?}")
            }
            Expression::Literal(l) => assert!(
                !matches!(
                    l,
                    Literal::F16(_) | Literal::F32(_) | Literal::F64(_) | Literal::AbstractFloat(_)
                ),
                "{name} uses a float literal {l:?}"
            ),
            Expression::ImageSample { .. } => panic!("{name} samples a texture"),
            _ => {}
        }
    }
}

#[test]
fn a_drifted_constant_or_member_is_caught() {
    // The checks above compare against the shader text; prove they would notice a change.
    let drifted = SHADER_SOURCE.replace("const MILLI: i32 = 1000;", "const MILLI: i32 = 1001;");
    let m = naga::front::wgsl::parse_str(&drifted).expect("parses");
    assert_eq!(wgsl_constants(&m)["MILLI"], (true, 1001));
    assert_ne!(i64::from(MILLI), 1001);
    // A gene record's bit field too.
    let line = "const SITE_FN_SHIFT: u32 = 5u;";
    assert!(
        SHADER_SOURCE.contains(line),
        "the shader has no line `{line}`"
    );
    let drifted = SHADER_SOURCE.replace(line, "const SITE_FN_SHIFT: u32 = 6u;");
    let m = naga::front::wgsl::parse_str(&drifted).expect("parses");
    assert_eq!(wgsl_constants(&m)["SITE_FN_SHIFT"], (false, 6));
    assert_ne!(i64::from(SITE_FN_SHIFT), 6);
    let swapped = SHADER_SOURCE.replacen("    x: i32,\n    y: i32,", "    y: i32,\n    x: i32,", 1);
    assert_ne!(swapped, SHADER_SOURCE);
    let m = naga::front::wgsl::parse_str(&swapped).expect("parses");
    let (_, ty) = m
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some("DroneResult"))
        .unwrap();
    let TypeInner::Struct { members, .. } = &ty.inner else {
        unreachable!()
    };
    assert_eq!(members[0].name.as_deref(), Some("y"));
}
