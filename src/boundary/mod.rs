//! Boundaries: the domain box with periodic axes ([`periodic`]) and plane walls ([`wall`]).

pub mod periodic;
pub mod wall;

pub use periodic::Domain;
pub use wall::Wall;
