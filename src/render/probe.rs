//! Device probes: what the hardware sampler returns for a volume, and buffer round
//! trips. Tests use them to prove the GPU format chosen for each voxel type.

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::error::Result;
use crate::shaders;
use crate::vk::barrier::{self, COMPUTE_WRITE, HOST_READ, TRANSFER_READ, TRANSFER_WRITE};
use crate::vk::buffer::Buffer;
use crate::vk::commands::{Commands, DEFAULT_TIMEOUT};
use crate::vk::image::{Image3d, Sampler};
use crate::vk::pipeline::{Binding, ComputePipeline, DescriptorSet, PipelineLayout, Resource};
use crate::vk::Context;
use crate::volume::{GpuEncoding, Volume, VoxelData};

/// Which GPU format the probe stores the volume in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProbeFormat {
    /// The format isocast uses for this voxel type ([`Volume::encoding`]).
    Chosen,
    /// R8_UNORM, for 8-bit volumes only: what a naive upload would use.
    R8Unorm,
}

/// One probe result: hardware trilinear at the position, and the texel at its floor,
/// both in data units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeSample {
    /// Hardware trilinear sample at the position, in data units.
    pub filtered: f64,
    /// The texel at the position's floor, in data units.
    pub fetched: f64,
}

/// Samples `volume` on the GPU at index-space `positions`.
pub fn sample_volume(
    ctx: &Context,
    volume: &Volume,
    positions: &[[f32; 3]],
    format: ProbeFormat,
) -> Result<Vec<ProbeSample>> {
    let device = &ctx.device;
    let encoding = match (format, &volume.data) {
        (ProbeFormat::R8Unorm, VoxelData::U8(_)) => GpuEncoding {
            format: vk::Format::R8_UNORM,
            texel_bytes: 1,
            scale: 1.0 / 255.0,
            offset: 0.0,
        },
        (ProbeFormat::R8Unorm, _) => {
            return Err(crate::error::invalid(
                "probe format",
                "R8_UNORM needs an 8-bit volume",
            ))
        }
        (ProbeFormat::Chosen, _) => volume.encoding(),
    };
    let mut commands = Commands::new(device)?;
    let image = Image3d::new(device, "probe volume", volume.dims, encoding.format)?;
    let slice = volume.dims[0] as usize * volume.dims[1] as usize;
    image.upload(
        &mut commands,
        encoding.texel_bytes,
        DEFAULT_TIMEOUT,
        |z0, _z1, out| match (&volume.data, encoding.texel_bytes) {
            (VoxelData::U8(v), 1) => {
                out.copy_from_slice(&v[z0 as usize * slice..][..out.len()]);
                Ok(())
            }
            _ => volume.encode_into(z0 as usize * slice, out),
        },
    )?;
    let sampler = Sampler::linear_clamp(device)?;
    let count = positions.len() as u64;
    let mut input = Buffer::new(
        device,
        "probe positions",
        count * 16,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::CpuToGpu,
    )?;
    let bytes: Vec<u8> = positions
        .iter()
        .flat_map(|p| [p[0], p[1], p[2], 0.0])
        .flat_map(f32::to_ne_bytes)
        .collect();
    input.write(&bytes);
    let output = Buffer::new(
        device,
        "probe samples",
        count * 8,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::GpuToCpu,
    )?;
    let push: Vec<u8> = [volume.dims[0], volume.dims[1], volume.dims[2], count as u32]
        .iter()
        .flat_map(|v| v.to_ne_bytes())
        .collect();
    run_probe(
        ctx,
        &mut commands,
        ("probe", shaders::PROBE),
        &[Binding::SampledImage, Binding::Storage, Binding::Storage],
        &[
            (0, Resource::SampledImage(image.view(), sampler.raw)),
            (1, Resource::Buffer(&input)),
            (2, Resource::Buffer(&output)),
        ],
        &push,
        count,
        &output,
    )?;
    let to_data = |g: f32| (f64::from(g) - encoding.offset) / encoding.scale;
    Ok(output.mapped()[..(count * 8) as usize]
        .chunks_exact(8)
        .map(|b| ProbeSample {
            filtered: to_data(f32::from_ne_bytes([b[0], b[1], b[2], b[3]])),
            fetched: to_data(f32::from_ne_bytes([b[4], b[5], b[6], b[7]])),
        })
        .collect())
}

/// Uploads `bytes` to a device-local buffer and reads them back through two copies.
pub fn buffer_round_trip(ctx: &Context, bytes: &[u8]) -> Result<Vec<u8>> {
    let device = &ctx.device;
    let size = bytes.len() as u64;
    let mut upload = Buffer::new(
        device,
        "round-trip upload",
        size,
        vk::BufferUsageFlags::TRANSFER_SRC,
        MemoryLocation::CpuToGpu,
    )?;
    upload.write(bytes);
    let middle = Buffer::new(
        device,
        "round-trip device",
        size,
        vk::BufferUsageFlags::TRANSFER_SRC | vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuOnly,
    )?;
    let readback = Buffer::new(
        device,
        "round-trip readback",
        size,
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )?;
    let mut commands = Commands::new(device)?;
    let cmd = commands.begin()?;
    crate::vk::buffer::record_copy(device, cmd, &upload, &middle, size);
    barrier::buffer(device, cmd, &middle, TRANSFER_WRITE, TRANSFER_READ);
    crate::vk::buffer::record_copy(device, cmd, &middle, &readback, size);
    barrier::buffer(device, cmd, &readback, TRANSFER_WRITE, HOST_READ);
    commands.submit_and_wait(DEFAULT_TIMEOUT)?;
    Ok(readback.mapped()[..bytes.len()].to_vec())
}

/// One evaluation of Parker's cubic: a cell's corners (bit 0 = +x, bit 1 = +y,
/// bit 2 = +z), the cell-local entry point, the direction per unit parameter, and s.
#[derive(Clone, Copy, Debug)]
pub struct CubicCase {
    /// Values at the cell's 8 corners (bit 0 = +x, bit 1 = +y, bit 2 = +z).
    pub corners: [f32; 8],
    /// Cell-local entry point of the ray.
    pub entry: [f32; 3],
    /// Ray direction per unit of the parameter s, cell-local.
    pub dir: [f32; 3],
    /// The parameter at which the cubic is evaluated.
    pub s: f32,
}

/// Evaluates the kernel's own Parker cubic (glsl/cubic.glsl) for each case on the GPU.
pub fn evaluate_parker_cubic(ctx: &Context, cases: &[CubicCase]) -> Result<Vec<f32>> {
    let device = &ctx.device;
    let count = cases.len() as u64;
    let mut input = Buffer::new(
        device,
        "cubic cases",
        count * 64,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::CpuToGpu,
    )?;
    let bytes: Vec<u8> = cases
        .iter()
        .flat_map(|c| {
            let mut v = c.corners.to_vec();
            v.extend([
                c.entry[0], c.entry[1], c.entry[2], 0.0, c.dir[0], c.dir[1], c.dir[2], c.s,
            ]);
            v
        })
        .flat_map(f32::to_ne_bytes)
        .collect();
    input.write(&bytes);
    let output = Buffer::new(
        device,
        "cubic values",
        count * 4,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::GpuToCpu,
    )?;
    run_probe(
        ctx,
        &mut Commands::new(device)?,
        ("cubic probe", shaders::CUBIC_PROBE),
        &[Binding::Storage, Binding::Storage],
        &[
            (0, Resource::Buffer(&input)),
            (1, Resource::Buffer(&output)),
        ],
        &(count as u32).to_ne_bytes(),
        count,
        &output,
    )?;
    Ok(output.mapped()[..(count * 4) as usize]
        .chunks_exact(4)
        .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

/// Runs a one-dimensional probe kernel (64 invocations per workgroup) over `count` items
/// and waits; `output` is then readable by the host.
#[allow(clippy::too_many_arguments)] // one argument per part of the dispatch
fn run_probe(
    ctx: &Context,
    commands: &mut Commands,
    (name, spirv): (&str, &[u8]),
    bindings: &[Binding],
    resources: &[(u32, Resource<'_>)],
    push: &[u8],
    count: u64,
    output: &Buffer,
) -> Result<()> {
    let device = &ctx.device;
    let layout = PipelineLayout::new(device, bindings, push.len() as u32)?;
    let pipeline = ComputePipeline::new(device, &layout, name, spirv, &[])?;
    let set = DescriptorSet::new(device, &layout)?;
    set.write(resources);
    let cmd = commands.begin()?;
    pipeline.record_dispatch(
        cmd,
        &layout,
        &set,
        push,
        [(count as u32).div_ceil(64), 1, 1],
    );
    barrier::buffer(device, cmd, output, COMPUTE_WRITE, HOST_READ);
    commands.submit_and_wait(DEFAULT_TIMEOUT)
}
