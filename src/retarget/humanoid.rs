//! Which joint of a skeleton is which humanoid bone (the VRM 1.0 set).
#![forbid(unsafe_code)]
