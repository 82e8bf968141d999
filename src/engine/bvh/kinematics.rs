//! Forward kinematics: global joint transforms of a frame (intrinsic rotations in channel
//! order, `parent_global * translate(offset + position channels) * R`).

use glam::{DMat3, DVec3};

use super::{Bvh, Channel, Joint, JointTransform};

impl Bvh {
    /// Global transforms of every joint at `frame`. A frame index past the end, or a frame
    /// row too short for a joint's channels, gives that joint its rest pose (channels 0).
    /// A joint whose parent does not come before it is treated as a root.
    pub fn global_transforms(&self, frame: usize) -> Vec<JointTransform> {
        let values = self.frames.get(frame).map_or(&[][..], Vec::as_slice);
        let mut out: Vec<JointTransform> = Vec::with_capacity(self.joints.len());
        let mut first_channel = 0;
        for (i, joint) in self.joints.iter().enumerate() {
            let end = first_channel + joint.channels.len();
            let channel_values = values.get(first_channel..end).unwrap_or(&[]);
            first_channel = end;
            let (translation, rotation) = joint.local_transform(channel_values);
            let parent = joint.parent.filter(|&p| p < i).and_then(|p| out.get(p));
            out.push(match parent {
                Some(p) => JointTransform {
                    position: p.position + p.rotation * translation,
                    rotation: p.rotation * rotation,
                },
                None => JointTransform {
                    position: translation,
                    rotation,
                },
            });
        }
        out
    }

    /// Global positions of every joint at `frame` (see [`Bvh::global_transforms`]).
    pub fn global_positions(&self, frame: usize) -> Vec<DVec3> {
        self.global_transforms(frame)
            .iter()
            .map(|t| t.position)
            .collect()
    }

    /// Global rotations of every joint at `frame` (see [`Bvh::global_transforms`]).
    pub fn global_rotations(&self, frame: usize) -> Vec<DMat3> {
        self.global_transforms(frame)
            .iter()
            .map(|t| t.rotation)
            .collect()
    }
}

impl Joint {
    /// Translation and rotation relative to the parent for this joint's channel values.
    fn local_transform(&self, values: &[f64]) -> (DVec3, DMat3) {
        let mut translation = self.offset;
        let mut rotation = DMat3::IDENTITY;
        for (channel, &v) in self.channels.iter().zip(values) {
            match channel {
                Channel::Xposition => translation.x += v,
                Channel::Yposition => translation.y += v,
                Channel::Zposition => translation.z += v,
                Channel::Xrotation => rotation *= DMat3::from_rotation_x(v.to_radians()),
                Channel::Yrotation => rotation *= DMat3::from_rotation_y(v.to_radians()),
                Channel::Zrotation => rotation *= DMat3::from_rotation_z(v.to_radians()),
            }
        }
        (translation, rotation)
    }
}
