//! The robust min–max MPC of Fontes & Magni (2003): the feedback policies
//! (`k_aux`, and the MPC over bang–bang strategies) as a library with no IPC,
//! and the `controller` process around them ([`cli`]).
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod cli;
pub mod node;
pub mod policy;
pub mod solver;
