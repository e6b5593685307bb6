//! Model builders for the paper's tasks (and, later, scenario files).

pub mod navigation;
