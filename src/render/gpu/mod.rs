//! The technique on the GPU: targets, pipelines and the recording of a frame's
//! pass list. It knows neither the scene nor the plan: what to draw arrives as
//! `frame::passes::Pass`es and `frame::data::FrameData`.

pub mod distance;
pub mod images;
pub mod main_pass;
pub mod planar;
pub mod prefilter;
pub mod probe;
pub mod record;
pub mod sets;
pub mod timing;
pub mod trace_pass;
pub mod view;
