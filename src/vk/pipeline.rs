//! Compute pipelines (one descriptor set, push constants, specialization constants) and
//! the descriptor set bound to them.

use std::sync::Arc;

use ash::vk;

use super::buffer::Buffer;
use super::device::Device;
use crate::error::{Result, VkContext};

/// One resource a kernel binds, in binding order.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Binding {
    Uniform,
    Storage,
    SampledImage,
    StorageImage,
    /// A buffer read as words through its texel view (`Buffer::words_view`).
    TexelWords,
}

impl Binding {
    /// The descriptor type of a kernel binding.
    pub(crate) fn descriptor_type(self) -> vk::DescriptorType {
        match self {
            Binding::Uniform => vk::DescriptorType::UNIFORM_BUFFER,
            Binding::Storage => vk::DescriptorType::STORAGE_BUFFER,
            Binding::SampledImage => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            Binding::StorageImage => vk::DescriptorType::STORAGE_IMAGE,
            Binding::TexelWords => vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
        }
    }
}

/// The descriptor set layout and pipeline layout shared by every variant of a kernel.
pub(crate) struct PipelineLayout {
    device: Arc<Device>,
    /// The descriptor set layout.
    pub set_layout: vk::DescriptorSetLayout,
    /// The pipeline layout.
    pub raw: vk::PipelineLayout,
    bindings: Vec<Binding>,
    /// The name its objects (and descriptor sets made for it) carry.
    name: String,
}

impl PipelineLayout {
    /// A set layout with one compute descriptor per binding, in order, and a pipeline
    /// layout with `push_constant_bytes` of push constants, named after their shape.
    pub fn new(
        device: &Arc<Device>,
        bindings: &[Binding],
        push_constant_bytes: u32,
    ) -> Result<Self> {
        let name = format!(
            "layout of {} bindings, {push_constant_bytes} push bytes",
            bindings.len()
        );
        Self::named(device, &name, bindings, push_constant_bytes)
    }

    /// As [`new`](Self::new), with the objects named `name` ("`name` set layout",
    /// "`name` layout") and descriptor sets made for it "`name` set".
    pub fn named(
        device: &Arc<Device>,
        name: &str,
        bindings: &[Binding],
        push_constant_bytes: u32,
    ) -> Result<Self> {
        let layout_bindings: Vec<vk::DescriptorSetLayoutBinding> = bindings
            .iter()
            .enumerate()
            .map(|(i, b)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_type(b.descriptor_type())
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings);
        // SAFETY: valid create info; destroyed in Drop.
        let set_layout = unsafe { device.raw.create_descriptor_set_layout(&info, None) }
            .context(|| format!("creating descriptor set layout {name}"))?;
        device.set_name(set_layout, &format!("{name} set layout"));
        let mut layout = Self {
            device: device.clone(),
            set_layout,
            raw: vk::PipelineLayout::null(),
            bindings: bindings.to_vec(),
            name: name.to_owned(),
        };
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::COMPUTE)
            .size(push_constant_bytes)];
        let set_layouts = [set_layout];
        let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
        if push_constant_bytes > 0 {
            info = info.push_constant_ranges(&ranges);
        }
        // SAFETY: valid create info; destroyed in Drop.
        layout.raw = unsafe { device.raw.create_pipeline_layout(&info, None) }
            .context(|| format!("creating pipeline layout {name}"))?;
        device.set_name(layout.raw, &format!("{name} layout"));
        Ok(layout)
    }
}

impl Drop for PipelineLayout {
    fn drop(&mut self) {
        // SAFETY: no pipeline made with this layout is in use by pending work (owners wait);
        // a null layout (creation failed) is ignored.
        unsafe { self.device.raw.destroy_pipeline_layout(self.raw, None) };
        // SAFETY: as above.
        unsafe {
            self.device
                .raw
                .destroy_descriptor_set_layout(self.set_layout, None)
        };
    }
}

/// A compute pipeline: one kernel with fixed specialization constants.
pub(crate) struct ComputePipeline {
    device: Arc<Device>,
    /// The compute pipeline.
    pub raw: vk::Pipeline,
}

impl ComputePipeline {
    /// `spirv` is the kernel; `constants` are `(constant_id, value)` pairs.
    pub fn new(
        device: &Arc<Device>,
        layout: &PipelineLayout,
        name: &str,
        spirv: &[u8],
        constants: &[(u32, u32)],
    ) -> Result<Self> {
        let code = ash::util::read_spv(&mut std::io::Cursor::new(spirv)).map_err(|e| {
            crate::Error::Io {
                context: format!("reading SPIR-V of {name}"),
                source: e,
            }
        })?;
        let module_info = vk::ShaderModuleCreateInfo::default().code(&code);
        // SAFETY: `code` is SPIR-V compiled by build.rs; the module is destroyed below.
        let module = unsafe { device.raw.create_shader_module(&module_info, None) }
            .context(|| format!("creating shader module {name}"))?;
        device.set_name(module, name);
        let entries: Vec<vk::SpecializationMapEntry> = constants
            .iter()
            .enumerate()
            .map(|(i, &(id, _))| {
                vk::SpecializationMapEntry::default()
                    .constant_id(id)
                    .offset(4 * i as u32)
                    .size(4)
            })
            .collect();
        let data: Vec<u8> = constants
            .iter()
            .flat_map(|&(_, v)| v.to_ne_bytes())
            .collect();
        let specialization = vk::SpecializationInfo::default()
            .map_entries(&entries)
            .data(&data);
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(c"main")
            .specialization_info(&specialization);
        let info = [vk::ComputePipelineCreateInfo::default()
            .stage(stage)
            .layout(layout.raw)];
        // SAFETY: the create info and everything it points to are alive for the call.
        let result = unsafe {
            device
                .raw
                .create_compute_pipelines(vk::PipelineCache::null(), &info, None)
        };
        // SAFETY: the module is no longer needed once the pipeline exists (or failed).
        unsafe { device.raw.destroy_shader_module(module, None) };
        let raw = result
            .map_err(|(_, e)| e)
            .context(|| format!("creating compute pipeline {name}"))?[0];
        device.set_name(raw, name);
        Ok(Self {
            device: device.clone(),
            raw,
        })
    }
}

impl Drop for ComputePipeline {
    fn drop(&mut self) {
        // SAFETY: owners wait for pending work before dropping.
        unsafe { self.device.raw.destroy_pipeline(self.raw, None) };
    }
}

/// A resource to write into a descriptor set binding.
pub(crate) enum Resource<'a> {
    Buffer(&'a Buffer),
    SampledImage(vk::ImageView, vk::Sampler),
    StorageImage(vk::ImageView),
    TexelWords(&'a Buffer),
}

/// A descriptor pool holding exactly one set for a layout.
pub(crate) struct DescriptorSet {
    device: Arc<Device>,
    pool: vk::DescriptorPool,
    /// The descriptor set.
    pub raw: vk::DescriptorSet,
}

impl DescriptorSet {
    /// Creates a pool and allocates from it one set for `layout`, named "`layout` set".
    pub fn new(device: &Arc<Device>, layout: &PipelineLayout) -> Result<Self> {
        let name = format!("{} set", layout.name);
        let sizes: Vec<vk::DescriptorPoolSize> = layout
            .bindings
            .iter()
            .map(|b| {
                vk::DescriptorPoolSize::default()
                    .ty(b.descriptor_type())
                    .descriptor_count(1)
            })
            .collect();
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(1)
            .pool_sizes(&sizes);
        // SAFETY: valid create info; destroyed in Drop.
        let pool = unsafe { device.raw.create_descriptor_pool(&info, None) }
            .context(|| format!("creating the descriptor pool of {name}"))?;
        device.set_name(pool, &format!("{name} pool"));
        let mut set = Self {
            device: device.clone(),
            pool,
            raw: vk::DescriptorSet::null(),
        };
        let layouts = [layout.set_layout];
        let alloc = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(pool)
            .set_layouts(&layouts);
        // SAFETY: the pool has room for this one set.
        set.raw = unsafe { device.raw.allocate_descriptor_sets(&alloc) }
            .context(|| format!("allocating descriptor set {name}"))?[0];
        device.set_name(set.raw, &name);
        Ok(set)
    }

    /// Points each binding at a resource. The set must not be in use by pending work.
    pub fn write(&self, resources: &[(u32, Resource<'_>)]) {
        let buffer_infos: Vec<[vk::DescriptorBufferInfo; 1]> = resources
            .iter()
            .map(|(_, r)| match r {
                Resource::Buffer(b) => [b.descriptor()],
                _ => [vk::DescriptorBufferInfo::default()],
            })
            .collect();
        let image_infos: Vec<[vk::DescriptorImageInfo; 1]> = resources
            .iter()
            .map(|(_, r)| match *r {
                Resource::SampledImage(view, sampler) => [vk::DescriptorImageInfo::default()
                    .image_view(view)
                    .sampler(sampler)
                    .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)],
                Resource::StorageImage(view) => [vk::DescriptorImageInfo::default()
                    .image_view(view)
                    .image_layout(vk::ImageLayout::GENERAL)],
                Resource::Buffer(_) | Resource::TexelWords(_) => {
                    [vk::DescriptorImageInfo::default()]
                }
            })
            .collect();
        let texel_views: Vec<[vk::BufferView; 1]> = resources
            .iter()
            .map(|(_, r)| match r {
                Resource::TexelWords(b) => [b.words_view()],
                _ => [vk::BufferView::null()],
            })
            .collect();
        let writes: Vec<vk::WriteDescriptorSet> = resources
            .iter()
            .enumerate()
            .map(|(i, (binding, r))| {
                let w = vk::WriteDescriptorSet::default()
                    .dst_set(self.raw)
                    .dst_binding(*binding);
                match r {
                    Resource::Buffer(b) => w
                        .descriptor_type(b.descriptor_type())
                        .buffer_info(&buffer_infos[i]),
                    Resource::SampledImage(..) => w
                        .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                        .image_info(&image_infos[i]),
                    Resource::StorageImage(_) => w
                        .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                        .image_info(&image_infos[i]),
                    Resource::TexelWords(_) => w
                        .descriptor_type(vk::DescriptorType::UNIFORM_TEXEL_BUFFER)
                        .texel_buffer_view(&texel_views[i]),
                }
            })
            .collect();
        // SAFETY: every write names a binding of this set's layout with a matching type, and
        // the set is not in use by pending work (the caller's contract).
        unsafe { self.device.raw.update_descriptor_sets(&writes, &[]) };
    }
}

impl Drop for DescriptorSet {
    fn drop(&mut self) {
        // SAFETY: no pending work uses the set; destroying the pool frees it.
        unsafe { self.device.raw.destroy_descriptor_pool(self.pool, None) };
    }
}

impl ComputePipeline {
    /// Records bind + push constants + dispatch of `groups` workgroups.
    pub fn record_dispatch(
        &self,
        cmd: vk::CommandBuffer,
        layout: &PipelineLayout,
        set: &DescriptorSet,
        push: &[u8],
        groups: [u32; 3],
    ) {
        let device = &self.device.raw;
        // SAFETY: `cmd` is recording; pipeline, layout and set belong to
        // this device, are compatible, and stay alive until the submission's fence signals
        // (their owner waits before dropping them).
        unsafe { device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.raw) };
        // SAFETY: as above; the set matches set 0 of `layout`.
        unsafe {
            device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                layout.raw,
                0,
                &[set.raw],
                &[],
            )
        };
        if !push.is_empty() {
            // SAFETY: as above; `push` fits the layout's push-constant range.
            unsafe {
                device.cmd_push_constants(cmd, layout.raw, vk::ShaderStageFlags::COMPUTE, 0, push)
            };
        }
        // SAFETY: as above; a compute pipeline and its set are bound.
        unsafe { device.cmd_dispatch(cmd, groups[0], groups[1], groups[2]) };
    }
}
