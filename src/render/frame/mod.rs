//! One frame as data, pure CPU: where every probe lives in the images
//! (`layout`), what the shaders read (`data`), and the list of passes that
//! records it with what each reads and writes (`passes`).

pub mod data;
pub mod layout;
pub mod passes;
