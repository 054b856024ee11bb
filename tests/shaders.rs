//! Every WGSL kernel and variant parses, validates and translates to SPIR-V with naga, without a
//! GPU; the pairing rule holds; the host structs match the WGSL layouts.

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
        // Every binding the spec declares is declared by the shader, in order.
        let mut bindings: Vec<u32> =
            module.global_variables.iter().filter_map(|(_, g)| g.binding.as_ref().map(|b| b.binding)).collect();
        bindings.sort_unstable();
        assert_eq!(bindings, (0..spec.bindings.len() as u32).collect::<Vec<_>>(), "{}: bindings", spec.name);
    }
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
    }
}

#[test]
fn host_structs_match_wgsl_layouts() {
    use sable::gpu::layout::{Level, PairParams, Params, ScanInfo, Wall};
    let mut expected = vec![
        ("Params", std::mem::size_of::<Params>()),
        ("Wall", std::mem::size_of::<Wall>()),
        ("Level", std::mem::size_of::<Level>()),
        ("PairParams", std::mem::size_of::<PairParams>()),
    ];
    let check = |module: &naga::Module, expected: &[(&str, usize)]| {
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        for (name, size) in expected {
            let (h, _) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some(*name)).expect(name);
            assert_eq!(layouter[h].size as usize, *size, "{name}");
        }
    };
    check(&parse(&kernels::forces::SPEC), &expected);
    expected = vec![("ScanInfo", std::mem::size_of::<ScanInfo>())];
    check(&parse(&kernels::prefix_sum::SPEC), &expected);
    expected = vec![("CdInfo", std::mem::size_of::<sable::gpu::layout::CdInfo>())];
    check(&parse(&kernels::cd_jacobi::SPEC), &expected);
}
