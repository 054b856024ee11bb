//! Boundaries: the domain box with periodic axes ([`periodic`]), plane walls ([`wall`]) and
//! their servo control ([`servo`]), and the outflow of grains that leave the domain ([`outflow`]).

pub mod outflow;
pub mod periodic;
pub mod servo;
pub mod wall;

pub use periodic::Domain;
pub use wall::Wall;
