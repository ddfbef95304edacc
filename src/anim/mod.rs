//! Motion: BVH text → a flat skeleton and its frames → every joint's world matrix at any time.
//!
//! Read in this order: [`bvh`] (the file format and its errors), [`skeleton`] (joints in
//! parent-before-child order, the rest pose), [`pose`] (the hierarchy walk, once per frame).
#![forbid(unsafe_code)]

pub mod bind_pose;
pub mod bvh;
pub mod demo;
pub(crate) mod pieces;
pub mod pose;
pub mod skeleton;

pub use bind_pose::{BindPose, ChosenPose};
pub use bvh::{Bvh, BvhError, Motion};
pub use pose::{Clip, NonFinite, PoseAt, TranslationMode, Wrap};
pub use skeleton::{Bone, Channel, EndSite, Joint, Skeleton, TranslationRule, UpAxis, UpGuess};
