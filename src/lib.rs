//! leansss facade
