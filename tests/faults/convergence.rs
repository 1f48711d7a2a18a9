//! placeholder until the convergence guards land
