//! Small synthetic volumes where the surface is degenerate, 8-bit so that integer iso
//! values equal sample values exactly, as they do on real scans.
#![allow(dead_code)] // each test binary uses a different subset

use glam::{DVec3, Vec3};
use isocast::{Camera, Volume, VoxelData};

/// An 8-bit volume from a function of the sample's index position.
pub fn u8_volume(name: &str, dims: [u32; 3], f: impl Fn(DVec3) -> f64) -> Volume {
    let mut data = Vec::with_capacity(dims.iter().product::<u32>() as usize);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let v = f(DVec3::new(f64::from(i), f64::from(j), f64::from(k)));
                data.push(v.round().clamp(0.0, 255.0) as u8);
            }
        }
    }
    Volume::new(name, dims, [1.0; 3], VoxelData::U8(data)).unwrap()
}

/// A quantized ball: one step of 1 every 2 voxels of radius, so wide terraces where
/// whole cells are flat at each integer value (iso 40 is the terrace at radius 8–10).
pub fn terraces() -> Volume {
    let c = DVec3::splat(11.5);
    u8_volume("terraces", [24; 3], |p| {
        40.0 + 0.5 * (9.0 - (p - c).length())
    })
}

/// Zeros around one cell whose 8 corners are exactly 40 (cell (2, 2, 2) of 5³).
pub fn flat_cell() -> Volume {
    u8_volume("flat-cell", [6; 3], |p| {
        let inside = |x: f64| (2.0..=3.0).contains(&x);
        if inside(p.x) && inside(p.y) && inside(p.z) {
            40.0
        } else {
            0.0
        }
    })
}

/// A slab of 80 along the z = 0 face, 5 samples deep (cut by every side face: caps, some
/// seen through macrocells that hold no candidate), and above it a ball centred on the
/// x = 0 face whose samples are at most 40: a plateau of exactly 40 on that face.
pub fn touching_faces() -> Volume {
    let c = DVec3::new(0.0, 10.0, 10.0);
    u8_volume("touching-faces", [20; 3], |p| {
        if p.z <= 5.0 {
            80.0
        } else {
            (40.0 + 10.0 * (5.0 - (p - c).length())).clamp(0.0, 40.0)
        }
    })
}

/// Zeros but sample (3, 3, 3), which is 40: at iso 40 the object is that one point.
pub fn spike() -> Volume {
    u8_volume("spike", [7; 3], |p| {
        if p == DVec3::splat(3.0) {
            40.0
        } else {
            0.0
        }
    })
}

/// One cell with c000 = c111 = 0 and the other corners 4: along the main diagonal
/// f(s) = 4(1 − (1−s)³ − s³), whose maximum 3 at the cell's centre touches iso 3.
pub fn diagonal_touch() -> Volume {
    u8_volume("diagonal-touch", [2; 3], |p| {
        if p == DVec3::ZERO || p == DVec3::ONE {
            0.0
        } else {
            4.0
        }
    })
}

/// The ray of the spike's test: along +z exactly through sample (3, 3, 3), the centre
/// pixel of a 3×3 image.
pub fn spike_camera() -> Camera {
    Camera {
        eye: Vec3::new(3.0, 3.0, -5.0),
        look_at: Vec3::new(3.0, 3.0, 3.0),
        up: Vec3::Y,
        fov_y_deg: 10.0,
    }
}

/// The ray of the diagonal touch: along the main diagonal through the cell's corner
/// (0, 0, 0), a 1×1 image.
pub fn diagonal_camera() -> Camera {
    Camera {
        eye: Vec3::splat(-2.0),
        look_at: Vec3::splat(0.5),
        up: Vec3::Z,
        fov_y_deg: 10.0,
    }
}

/// Oblique views of a volume, from outside and from inside.
pub fn views(extent: [f32; 3]) -> Vec<Camera> {
    vec![
        Camera::orbit(extent, -60.0, 25.0, 40.0),
        Camera::orbit(extent, 130.0, -40.0, 40.0),
        Camera::orbit(extent, 0.0, 0.0, 40.0),
    ]
}
