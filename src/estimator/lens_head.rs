//! The lens head: a small network run after the main one that reads the distortion from
//! what the image's lines say ([`crate::refine::LensReading`]) beside the main network's
//! own prediction. The main network barely reads the lens from the pixels it is given
//! (`models/README.md`); the lines, read at the photo's own resolution, do where they
//! agree.
//!
//! A head is an ONNX file with four inputs, `params` and `sigma` (`[1, 8]`, the main
//! network's normalized outputs), `size` (`[1, 2]`, as the main network's) and `lens`
//! (`[1, LENS_FEATURES]`, [`crate::refine::LensReading::features`]), three outputs:
//! `params` and `sigma` of the same form as the inputs, and `profile_sigma` (`[1, 3]`, the
//! standard deviation of the radial profile, the share by which a point at 0.5, 0.75 and 1
//! of the corner's radius moves); and metadata: `reading` (`lines-v1`), `lens_features`,
//! and the main model's `target_mean` and `target_scale`, which must match.
//! `training/train_head.py` writes such files.

use std::sync::Arc;

use tract_onnx::prelude::*;

use super::{invalid_model, output_row, parse_number_list, LensHeadOutput, ModelInfo, Plan};
use crate::parameters::PARAMETER_COUNT;
use crate::refine::LENS_FEATURES;
use crate::Error;

/// Points of the radial profile (`profile_sigma`).
pub(super) const PROFILE_POINTS: usize = 3;

/// The head shipped with the crate (see `models/README.md`).
pub const SHIPPED_HEAD: &[u8] = include_bytes!("../../models/dbc-lens-head.onnx");

/// The form of the reading this crate feeds (metadata `reading`).
const READING: &str = "lines-v1";

/// A loaded lens head.
#[derive(Clone)]
pub(super) struct LensHead {
    plan: Arc<Plan>,
}

impl LensHead {
    /// Loads a head for the main model described by `base`.
    pub(super) fn from_bytes(bytes: &[u8], base: &ModelInfo) -> Result<LensHead, Error> {
        if !base.uncertainty {
            return Err(invalid_model(
                "a lens head needs a main model with a sigma output",
            ));
        }
        let onnx = tract_onnx::onnx();
        let proto = onnx
            .proto_model_for_read(&mut &bytes[..])
            .map_err(|_| invalid_model("the lens head is not an ONNX file"))?;
        let get = |key: &str| {
            proto
                .metadata_props
                .iter()
                .find(|p| p.key == key)
                .map(|p| p.value.trim())
        };
        if get("reading") != Some(READING) {
            return Err(invalid_model("the lens head reads another form of lines"));
        }
        if get("lens_features").and_then(|v| v.parse::<usize>().ok()) != Some(LENS_FEATURES) {
            return Err(invalid_model("the lens head's lens_features do not match"));
        }
        let matches = |key: &str, want: &[f64; PARAMETER_COUNT]| {
            get(key).and_then(parse_number_list).is_some_and(|v| {
                v.len() == PARAMETER_COUNT
                    && v.iter()
                        .zip(want)
                        .all(|(a, b)| (a - b).abs() <= 1e-6 * b.abs().max(1e-6))
            })
        };
        if !matches("target_mean", &base.normalization.mean)
            || !matches("target_scale", &base.normalization.scale)
        {
            return Err(invalid_model(
                "the lens head was made for another main model (target_mean, target_scale)",
            ));
        }
        let model = onnx
            .model_for_proto_model(&proto)
            .map_err(|_| invalid_model("the lens head's graph cannot be read"))?;
        if model.inputs.len() != 4 || model.outputs.len() != 3 {
            return Err(invalid_model(
                "a lens head needs four inputs (params, sigma, size, lens) and three outputs",
            ));
        }
        let typed = model
            .with_input_fact(0, f32::fact([1, PARAMETER_COUNT]).into())
            .and_then(|m| m.with_input_fact(1, f32::fact([1, PARAMETER_COUNT]).into()))
            .and_then(|m| m.with_input_fact(2, f32::fact([1, 2]).into()))
            .and_then(|m| m.with_input_fact(3, f32::fact([1, LENS_FEATURES]).into()))
            .and_then(|m| m.into_optimized())
            .map_err(|_| invalid_model("the lens head's inputs are not as documented"))?;
        for (slot, width) in [PARAMETER_COUNT, PARAMETER_COUNT, PROFILE_POINTS]
            .into_iter()
            .enumerate()
        {
            let output = typed
                .output_fact(slot)
                .map_err(|_| invalid_model("a lens head output cannot be typed"))?;
            if output.shape.as_concrete() != Some(&[1, width][..]) {
                return Err(invalid_model(
                    "the lens head's outputs are not [1, 8], [1, 8] and [1, 3]",
                ));
            }
        }
        let plan = typed
            .into_runnable()
            .map_err(|_| invalid_model("the lens head cannot be planned"))?;
        Ok(LensHead {
            plan: Arc::new(plan),
        })
    }

    /// The head's normalized parameters and standard deviations.
    pub(super) fn run(
        &self,
        params: [f32; PARAMETER_COUNT],
        sigma: [f32; PARAMETER_COUNT],
        size: [f32; 2],
        lens: [f32; LENS_FEATURES],
    ) -> Result<LensHeadOutput, Error> {
        let row = |v: &[f32]| -> Result<TValue, Error> {
            tract_ndarray::Array2::from_shape_vec((1, v.len()), v.to_vec())
                .map(|a| Tensor::from(a).into())
                .map_err(|_| invalid_model("a lens head input has the wrong size"))
        };
        let outputs = self
            .plan
            .run(tvec!(row(&params)?, row(&sigma)?, row(&size)?, row(&lens)?))
            .map_err(|_| invalid_model("the lens head failed to run"))?;
        Ok(LensHeadOutput {
            params: output_row(&outputs, 0)?,
            sigma: output_row(&outputs, 1)?,
            profile_sigma: output_row(&outputs, 2)?,
        })
    }
}
