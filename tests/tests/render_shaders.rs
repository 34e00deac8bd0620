//! Every WGSL module of the renderer parses, validates, and translates to GLSL ES 3.00 (WebGL2)
//! for each of its entry points, with the capabilities WebGL2 has (none beyond the baseline).

use ergoscan_core::render::SHADERS;
use naga::back::glsl;
use naga::valid::{Capabilities, ValidationFlags, Validator};

fn module(name: &str, source: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    let info = Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    (module, info)
}

#[test]
fn every_shader_validates_and_writes_glsl_es_300() {
    assert!(!SHADERS.is_empty());
    for (name, source) in SHADERS {
        let (module, info) = module(name, source);
        assert!(
            !module.entry_points.is_empty(),
            "{name} has no entry points"
        );
        for ep in &module.entry_points {
            let options = glsl::Options {
                version: glsl::Version::Embedded {
                    version: 300,
                    is_webgl: true,
                },
                writer_flags: glsl::WriterFlags::empty(),
                ..Default::default()
            };
            let pipeline = glsl::PipelineOptions {
                shader_stage: ep.stage,
                entry_point: ep.name.clone(),
                multiview: None,
            };
            let mut out = String::new();
            let mut writer = glsl::Writer::new(
                &mut out,
                &module,
                &info,
                &options,
                &pipeline,
                Default::default(),
            )
            .unwrap_or_else(|e| panic!("{name}::{}: {e}", ep.name));
            writer
                .write()
                .unwrap_or_else(|e| panic!("{name}::{}: {e}", ep.name));
            assert!(
                out.starts_with("#version 300 es"),
                "{name}::{}: {}",
                ep.name,
                &out[..40.min(out.len())]
            );
            assert!(out.contains("void main()"), "{name}::{}", ep.name);
            // WebGL2 has no storage buffers: nothing may use them.
            assert!(
                !out.contains("buffer "),
                "{name}::{} uses a storage buffer",
                ep.name
            );
        }
    }
}

#[test]
fn shaders_read_only_uniform_blocks_and_vertex_attributes() {
    // No storage buffers, storage textures or workgroup memory: what WebGL2 lacks. Globals are
    // uniform blocks or sampled textures (read with textureLoad).
    for (name, source) in SHADERS {
        let (module, _) = module(name, source);
        for (_, var) in module.global_variables.iter() {
            let sampled = matches!(
                module.types[var.ty].inner,
                naga::TypeInner::Image {
                    class: naga::ImageClass::Sampled { .. },
                    ..
                }
            );
            assert!(
                matches!(var.space, naga::AddressSpace::Uniform)
                    || (var.space == naga::AddressSpace::Handle && sampled),
                "{name}: global {:?} in {:?}",
                var.name,
                var.space
            );
        }
    }
}

#[test]
fn the_shaders_in_the_crate_are_the_files_in_shaders() {
    // include_str! compiles the files in; make sure the list covers the folder.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    files.sort();
    let mut listed: Vec<String> = SHADERS.iter().map(|(n, _)| n.to_string()).collect();
    listed.sort();
    assert_eq!(files, listed);
    for (name, source) in SHADERS {
        assert_eq!(std::fs::read_to_string(dir.join(name)).unwrap(), *source);
    }
}
