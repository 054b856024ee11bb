//! Every WGSL kernel and variant parses, validates and translates to SPIR-V with naga, without a
//! GPU; each kernel's bindings (name, access) are the WGSL's; the pairing rule holds; the host
//! structs match the WGSL layouts member by member.

use sable::gpu::kernels::{self, module_source, Variant};
use std::path::Path;

fn parse(spec: &kernels::KernelSpec) -> naga::Module {
    let src = module_source(spec);
    naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}:\n{}", spec.name, e.emit_to_string(&src)))
}

#[test]
fn every_kernel_and_variant_validates() {
    use naga::valid::{Capabilities, ValidationFlags, Validator};
    for spec in kernels::ALL {
        let module = parse(spec);
        let mut validator = Validator::new(ValidationFlags::all(), Capabilities::all());
        let info = validator
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}: {}", spec.name, e.emit_to_string(&module_source(spec))));
        for entry in spec.entries {
            assert!(module.entry_points.iter().any(|e| e.name == *entry), "{}: no entry point {entry}", spec.name);
        }
        for v in Variant::ALL {
            let mut constants = naga::back::PipelineConstants::default();
            for (k, x) in v.constants() {
                constants.insert(k.to_string(), x);
            }
            let (m, i) = naga::back::pipeline_constants::process_overrides(&module, &info, None, &constants)
                .unwrap_or_else(|e| panic!("{} {v:?}: {e}", spec.name));
            Validator::new(ValidationFlags::all(), Capabilities::all())
                .validate(&m)
                .unwrap_or_else(|e| panic!("{} {v:?}: {e:?}", spec.name));
            naga::back::spv::write_vec(&m, &i, &naga::back::spv::Options::default(), None)
                .unwrap_or_else(|e| panic!("{} {v:?}: SPIR-V: {e}", spec.name));
        }
        bindings_match(spec, &module);
    }
}

/// Each `@binding(k)` of the WGSL is binding k of the spec: the same name and the same access.
fn bindings_match(spec: &kernels::KernelSpec, module: &naga::Module) {
    use kernels::Access;
    use naga::{AddressSpace, StorageAccess};
    let mut found: Vec<(u32, String, Access)> = module
        .global_variables
        .iter()
        .filter_map(|(_, g)| {
            let b = g.binding.as_ref()?;
            assert_eq!(b.group, 0, "{}: {:?} is not in group 0", spec.name, g.name);
            let access = match g.space {
                AddressSpace::Uniform => Access::Uniform,
                AddressSpace::Storage { access } if access.contains(StorageAccess::STORE) => Access::ReadWrite,
                AddressSpace::Storage { .. } => Access::Read,
                other => panic!("{}: {:?} in {other:?}", spec.name, g.name),
            };
            Some((b.binding, g.name.clone().unwrap_or_default(), access))
        })
        .collect();
    found.sort_by_key(|f| f.0);
    let declared: Vec<(u32, String, Access)> =
        spec.bindings.iter().enumerate().map(|(k, b)| (k as u32, b.name.to_string(), b.access)).collect();
    assert_eq!(found, declared, "{}: the spec's bindings against the WGSL's", spec.name);
}

#[test]
fn pairing_rule_holds() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut shaders: Vec<String> = std::fs::read_dir(root.join("shaders"))
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "wgsl").then(|| p.file_stem().unwrap().to_string_lossy().into_owned())
        })
        .collect();
    shaders.sort();
    let mut specs: Vec<String> = kernels::ALL.iter().map(|s| s.name.to_string()).collect();
    specs.sort();
    assert_eq!(shaders, specs, "every shaders/k.wgsl has a KernelSpec and the other way round");
    for k in &shaders {
        for twin in [format!("src/cpu/{k}.rs"), format!("src/gpu/kernels/{k}.rs")] {
            assert!(root.join(&twin).exists(), "kernel {k} has no {twin}");
        }
        let wgsl = std::fs::read_to_string(root.join(format!("shaders/{k}.wgsl"))).unwrap();
        assert!(wgsl.contains(&format!("keep in sync with src/cpu/{k}.rs")), "{k}.wgsl names its CPU twin");
        // Its parity test, named in the list at the head of tests/parity.rs, exists.
        let parity = std::fs::read_to_string(root.join("tests/parity.rs")).unwrap();
        let test = parity
            .lines()
            .find_map(|l| l.strip_prefix(&format!("//! - `{k}`: `"))?.strip_suffix('`'))
            .unwrap_or_else(|| panic!("tests/parity.rs names no parity test for kernel {k}"));
        assert!(parity.contains(&format!("fn {test}()")), "kernel {k}: no parity test fn {test}");
    }
}

#[test]
fn host_structs_match_wgsl_layouts() {
    use sable::gpu::layout::{CdInfo, Level, PairParams, Params, ScanInfo, Wall};
    type Fields = &'static [(&'static str, usize)];
    let check = |spec: &kernels::KernelSpec, expected: &[(&str, usize, Fields)]| {
        let module = parse(spec);
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        for &(name, size, fields) in expected {
            let (h, ty) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some(name)).expect(name);
            assert_eq!(layouter[h].size as usize, size, "{name}: size");
            let naga::TypeInner::Struct { members, .. } = &ty.inner else { panic!("{name} is not a struct") };
            // Padding (pad, pad0, …) is checked by the size alone.
            let named = |(name, _): &(&str, usize)| !name.starts_with("pad");
            let wgsl: Vec<(&str, usize)> =
                members.iter().map(|m| (m.name.as_deref().unwrap_or(""), m.offset as usize)).filter(named).collect();
            let host: Vec<(&str, usize)> = fields.iter().copied().filter(named).collect();
            assert_eq!(wgsl, host, "{name}: the members (name, offset) of the WGSL against the host's");
        }
    };
    let size = std::mem::size_of::<Params>();
    check(
        &kernels::forces::SPEC,
        &[
            ("Params", size, Params::FIELDS),
            ("Wall", std::mem::size_of::<Wall>(), Wall::FIELDS),
            ("Level", std::mem::size_of::<Level>(), Level::FIELDS),
            ("PairParams", std::mem::size_of::<PairParams>(), PairParams::FIELDS),
        ],
    );
    check(&kernels::prefix_sum::SPEC, &[("ScanInfo", std::mem::size_of::<ScanInfo>(), ScanInfo::FIELDS)]);
    check(&kernels::cd_jacobi::SPEC, &[("CdInfo", std::mem::size_of::<CdInfo>(), CdInfo::FIELDS)]);
}
