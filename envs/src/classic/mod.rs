//! Classic-control benchmarks with Gymnasium-faithful dynamics (in progress).
