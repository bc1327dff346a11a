//! Linear-algebra kernels shared by the methods.

pub mod dense;
pub mod ldl;
mod small;

pub use dense::DenseCholesky;
pub use ldl::SparseLdl;
