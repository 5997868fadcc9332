//! The emitted WGSL runs on a GPU: every family's evaluation function at several degrees, in an f32 compute
//! shader on a Vulkan device (in CI Mesa's lavapipe, a software Vulkan implementation on the CPU, through wgpu),
//! agrees with sfr-core's f32 evaluators (`Basis::eval_unit_f32`) at 2000 directions to f32 rounding.
//!
//! The device may fuse a multiply and an add that the Rust code rounds separately (Vulkan lets it, SPIR-V from
//! WGSL carries no `NoContraction`), so the values are not bit-identical; near the poles at degree 10 they differ
//! by a few 1e-6, and the shader normalizes its input (one more rounding of the direction). The test holds the
//! device to the accuracy of the emitted function itself, run on the CPU with every operation rounded to f32
//! (`BasisShader::cpu`, the preamble included): against the f64 evaluator, the device's largest error (relative
//! to `max(1, |value|)`) over a program's directions is at most twice the CPU's plus one unit in the last place
//! of 1. It reports the largest device-to-Rust difference.
//!
//! Without a Vulkan device the test prints why and passes, unless `SFR_REQUIRE_VULKAN=1` (set by `.ci/run`,
//! which installs lavapipe), where it fails.

mod common;

use common::directions;
use sfr_core::{Basis, Domain, Family};
use sfr_shader::{BasisShader, Lang, Precision};
use wgpu::util::DeviceExt;

struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    name: String,
}

fn gpu() -> Result<Gpu, String> {
    let instance = wgpu::Instance::new(&wgpu::InstanceDescriptor {
        backends: wgpu::Backends::VULKAN,
        ..Default::default()
    });
    let adapter =
        pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
            .map_err(|e| format!("no Vulkan adapter: {e}"))?;
    let info = adapter.get_info();
    let (device, queue) =
        pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default()))
            .map_err(|e| format!("no device on {}: {e}", info.name))?;
    Ok(Gpu {
        device,
        queue,
        name: format!(
            "{} ({:?}, driver {} {})",
            info.name, info.device_type, info.driver, info.driver_info
        ),
    })
}

/// A compute shader calling `function` (returning `n` values) of `code` at every direction of a storage buffer,
/// into another.
fn module_source(code: &str, function: &str, n: usize) -> String {
    format!(
        "{code}
@group(0) @binding(0) var<storage, read> sfr_dirs: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> sfr_values: array<f32>;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {{
    let i = id.x;
    if (i >= arrayLength(&sfr_dirs)) {{
        return;
    }}
    var b = {function}(sfr_dirs[i].xyz);
    for (var k = 0u; k < {n}u; k++) {{
        sfr_values[i * {n}u + k] = b[k];
    }}
}}
",
    )
}

/// The `n` values of `function` of `code` at `dirs` (unit f32 directions), `dirs.len() x n`, read back from the
/// device.
fn run(gpu: &Gpu, code: &str, function: &str, n: usize, dirs: &[[f32; 3]]) -> Vec<f32> {
    let source = module_source(code, function, n);
    let module = gpu
        .device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sfr basis"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
    let pipeline = gpu
        .device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("sfr basis"),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
    let padded: Vec<f32> = dirs.iter().flat_map(|d| [d[0], d[1], d[2], 0.0]).collect();
    let input = gpu
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("directions"),
            contents: &padded
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect::<Vec<u8>>(),
            usage: wgpu::BufferUsages::STORAGE,
        });
    let bytes = (dirs.len() * n * 4) as u64;
    let output = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("values"),
        size: bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: input.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: output.as_entire_binding(),
            },
        ],
    });
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(dirs.len().div_ceil(64) as u32, 1, 1);
    }
    encoder.copy_buffer_to_buffer(&output, 0, &readback, 0, bytes);
    gpu.queue.submit([encoder.finish()]);
    let slice = readback.slice(..);
    slice.map_async(wgpu::MapMode::Read, |r| r.expect("map the readback buffer"));
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("the device finishes");
    let data = slice.get_mapped_range();
    data.chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

/// The device, or `None` (the test then passes with a message) unless `SFR_REQUIRE_VULKAN=1`.
fn device_or_skip() -> Option<Gpu> {
    match gpu() {
        Ok(g) => Some(g),
        Err(why) if std::env::var("SFR_REQUIRE_VULKAN").as_deref() == Ok("1") => {
            panic!("SFR_REQUIRE_VULKAN=1 but {why} (install mesa-vulkan-drivers)")
        }
        Err(why) => {
            eprintln!(
                "skipped: {why} (install mesa-vulkan-drivers, or set SFR_REQUIRE_VULKAN=1 to fail)"
            );
            None
        }
    }
}

#[test]
fn wgsl_evaluation_on_a_vulkan_device_agrees_with_the_rust_f32_evaluators() {
    let Some(gpu) = device_or_skip() else {
        return;
    };
    eprintln!("device: {}", gpu.name);
    let all = directions(2000);
    let mut programs = 0;
    let mut values = 0usize;
    let mut worst = (0.0f64, String::new());
    for family in Family::ALL {
        let degrees: Vec<u32> = match family.fixed_degree() {
            Some(d) => vec![d],
            None => vec![0, 1, 3, 6, 10],
        };
        for degree in degrees {
            let basis = Basis::new(family, degree).unwrap();
            let shader = BasisShader::new(family, degree, Lang::Wgsl, Precision::F32).unwrap();
            let dirs: Vec<[f32; 3]> = all
                .iter()
                .filter(|d| family.domain() == Domain::Sphere || d[2] >= 0.0)
                .map(|d| d.map(|c| c as f32))
                .collect();
            let got = run(
                &gpu,
                &shader.eval(),
                &shader.eval_name(),
                shader.len(),
                &dirs,
            );
            let n = basis.len();
            let cpu = shader.cpu().unwrap();
            let f32r = |v: f64| v as f32 as f64;
            let (mut want, mut exact, mut emitted) =
                (vec![0.0f32; n], vec![0.0f64; n], vec![0.0f64; n]);
            // the largest error against the f64 evaluator, relative to max(1, |value|), of the emitted function
            // (its direction preamble and program, every operation rounded to f32, on the CPU) and of the device
            let (mut rust, mut device) = (0.0f64, 0.0f64);
            for (d, row) in dirs.iter().zip(got.chunks_exact(n)) {
                basis.eval_unit_f32(*d, &mut want);
                basis.eval_unit(d.map(f64::from), &mut exact);
                cpu.run_rounded(&d.map(f64::from), &f32r, &mut emitted);
                for (k, (((&g, &w), &e), &c)) in
                    row.iter().zip(&want).zip(&exact).zip(&emitted).enumerate()
                {
                    let scale = e.abs().max(1.0);
                    rust = rust.max((c - e).abs() / scale);
                    device = device.max((f64::from(g) - e).abs() / scale);
                    let apart = f64::from((g - w).abs()) / scale;
                    if apart > worst.0 {
                        worst = (
                            apart,
                            format!("{family} {degree} value {k} at {d:?}: device {g}, Rust {w}"),
                        );
                    }
                }
                values += n;
            }
            // as accurate as the emitted function rounded to f32 on the CPU, within a factor 2 and one unit in
            // the last place of 1
            assert!(
                device <= 2.0 * rust + f64::from(f32::EPSILON),
                "{family} {degree}: device error {device:.2e}, f32 CPU error {rust:.2e} (of max(1, |value|))"
            );
            programs += 1;
        }
    }
    eprintln!(
        "{programs} programs, {values} values; largest device-to-Rust difference {:.2e} of max(1, |value|) ({})",
        worst.0, worst.1
    );
    assert_eq!(programs, 7 * 5 + 2);
}

/// The gradient functions on the device: every family at degrees 1, 3 and 6 (and `h4`, `h6`), at directions where
/// every family's gradient is bounded (`tests/gradient.rs`), held to the accuracy of the gradient program run on
/// the CPU in f32, against the same program in f64.
#[test]
fn wgsl_gradients_on_a_vulkan_device_agree_with_the_programs() {
    let Some(gpu) = device_or_skip() else {
        return;
    };
    let all = directions(1000);
    let mut programs = 0;
    for family in Family::ALL {
        let degrees: Vec<u32> = match family.fixed_degree() {
            Some(d) => vec![d],
            None => vec![1, 3, 6],
        };
        for degree in degrees {
            let shader = BasisShader::new(family, degree, Lang::Wgsl, Precision::F32).unwrap();
            let dirs: Vec<[f32; 3]> = all
                .iter()
                .filter(|d| match family.domain() {
                    Domain::Sphere => d[2].abs() < 0.98,
                    Domain::UpperHemisphere => (0.05..0.98).contains(&d[2]),
                })
                .map(|d| d.map(|c| c as f32))
                .collect();
            let n = 4 * shader.len();
            let got = run(&gpu, &shader.gradient(), &shader.gradient_name(), n, &dirs);
            let cpu = shader.cpu_gradient().unwrap();
            let f32r = |v: f64| v as f32 as f64;
            let (mut exact, mut rounded) = (vec![0.0f64; n], vec![0.0f64; n]);
            let (mut cpu_err, mut device_err) = (0.0f64, 0.0f64);
            for (d, row) in dirs.iter().zip(got.chunks_exact(n)) {
                let d64 = d.map(f64::from);
                cpu.run_rounded(&d64, &|v| v, &mut exact);
                cpu.run_rounded(&d64, &f32r, &mut rounded);
                for k in 0..n {
                    let scale = exact[k].abs().max(1.0);
                    cpu_err = cpu_err.max((rounded[k] - exact[k]).abs() / scale);
                    device_err = device_err.max((f64::from(row[k]) - exact[k]).abs() / scale);
                }
            }
            assert!(
                device_err <= 2.0 * cpu_err + f64::from(f32::EPSILON),
                "{family} {degree} gradients: device error {device_err:.2e}, f32 CPU error {cpu_err:.2e}"
            );
            programs += 1;
        }
    }
    assert_eq!(programs, 7 * 3 + 2);
}
