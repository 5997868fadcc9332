//! Gauss-Legendre quadrature (placeholder, being written).
