//! Retargeting: a clip made for one skeleton played on another, with other names, proportions
//! and rest poses.
//!
//! Read in this order: [`humanoid`] (which joint of a skeleton is which humanoid bone).
//!
//! No Vulkan here.
#![forbid(unsafe_code)]

pub mod humanoid;
