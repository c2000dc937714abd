//! demverify: verification of DEM codes against closed-form solutions.

pub mod analytic;
pub mod app;
pub mod cases;
pub mod check;
pub mod compare;
pub mod engine;
pub mod export;
pub mod grade;
pub mod junit;
pub mod outcome;
pub mod output;
pub mod package;
pub mod plan;
pub mod report;
pub mod reproduce;
pub mod results;
pub mod spec;
