//! Single-image calibration (feature `onnx`): the paper's network, run by tract, predicts
//! H-FOV, principal point and the five coefficients from one photo.
//!
//! A model is an ONNX file with two inputs, `image` (`[1, 1, H, W]`, gray in `[0, 1]`) and
//! `size` (`[1, 2]`, the photo's width and height divided by the model's `size_scale`),
//! one output `[1, 8]` of normalized [`CameraParameters`], and metadata: `input_width`,
//! `input_height`, `size_scale`, `output_order`, `target_mean`, `target_scale`. The
//! training recipe in `training/` writes such files; one is built into the crate
//! ([`Estimator::shipped`]), with a lens head: a second, small network that reads k1-k3
//! from what the photo's own lines say (`estimator/lens_head.rs`,
//! [`Estimator::with_lens_head`]).
//!
//! Layer: std (feature `onnx`), the top. Uses the core, [`crate::parameters`],
//! [`crate::refine`] and tract.

use std::path::Path;
use std::sync::Arc;

use tract_onnx::prelude::*;

use crate::gray::{luma_from_image, luma_from_u8};
use crate::parameters::{
    CameraParameters, ParameterNormalization, PARAMETER_COUNT, PARAMETER_NAMES,
};
use crate::refine::{
    image_curves, read_lens_curves, read_lens_gray, refine_curves, refine_gray, LensReading,
    RefineOptions, Refinement,
};
use crate::{Camera, Error, ImageSize};

mod lens_head;
mod resize;

use lens_head::LensHead;
pub use lens_head::SHIPPED_HEAD;
use resize::box_resize;

/// The model shipped with the crate (see `models/README.md`).
pub const SHIPPED_MODEL: &[u8] = include_bytes!("../models/dbc-compact.onnx");

/// What a model's metadata says about it.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInfo {
    /// Network input width, pixels.
    pub input_width: u32,
    /// Network input height, pixels.
    pub input_height: u32,
    /// The photo's size is fed as `(width / size_scale[0], height / size_scale[1])`.
    pub size_scale: [f32; 2],
    /// Maps the network's outputs back to [`CameraParameters`].
    pub normalization: ParameterNormalization,
    /// The backbone's name (`compact`, `resnet34`), if the file says.
    pub backbone: Option<String>,
    /// Whether the graph has a second output, `sigma` `[1, 8]`: a standard deviation per
    /// parameter, in the units of the normalized outputs.
    pub uncertainty: bool,
    /// How the photo becomes the input (metadata `resize`): `true` for `letterbox` (scaled
    /// to fit, aspect kept, centred on mid-grey 0.5), `false` for `squash` or no key
    /// (scaled to the input size whatever the aspect).
    pub letterbox: bool,
}

/// One prediction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The predicted camera, for the photo's own size (`fx = fy`), always usable: the whole
    /// image lies in its valid domain (see `distortion_scale`).
    pub camera: Camera<f64>,
    /// The photo's size.
    pub size: ImageSize,
    /// The network's eight parameters as predicted, de-normalized.
    pub parameters: CameraParameters,
    /// 1 when the predicted coefficients leave the whole image invertible; otherwise the
    /// factor in `[0, 1)` they were scaled by to make it so
    /// ([`Camera::scaled_into_domain`]).
    pub distortion_scale: f64,
    /// The network's standard deviation of each of `parameters`, in their units (radians
    /// for the H-FOV, fractions of the size for the principal point), for models that
    /// predict one ([`ModelInfo::uncertainty`]); `None` otherwise.
    pub sigma: Option<[f64; PARAMETER_COUNT]>,
    /// What the photo's lines said about the lens, for an estimator with a lens head
    /// ([`Estimator::has_lens_head`]), which read k1, k2 and k3 from it; `None` otherwise.
    pub lens: Option<LensReading>,
    /// The error to expect of the distortion at the image corners, as a fraction of the
    /// width (the unit of [`crate::refine::Refinement::expected_error`]): the lens head's
    /// standard deviation of the corner's displacement, widened by 1.9 to hold for
    /// re-imaged photographs and strong lenses as well as renders. `None` without a head.
    /// How well it predicts the actual error is measured in `models/README.md`.
    pub expected_error: Option<f64>,
}

/// A network prediction and its plumb-line refinement.
#[derive(Clone, Debug, PartialEq)]
pub struct RefinedEstimate {
    /// The network's prediction.
    pub network: Estimate,
    /// Its refinement; `refinement.camera` is the answer.
    pub refinement: Refinement,
}

impl RefinedEstimate {
    /// The refined camera (the network's where the lines did not suffice).
    #[must_use]
    pub fn camera(&self) -> &Camera<f64> {
        &self.refinement.camera
    }
}

/// What a lens head gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LensHeadOutput {
    /// The normalized parameters (the network's, with k1-k3 replaced).
    pub params: [f32; PARAMETER_COUNT],
    /// Their normalized standard deviations.
    pub sigma: [f32; PARAMETER_COUNT],
    /// The standard deviation of the radial profile: of the share by which a point at
    /// 0.5, 0.75 and 1 of the corner's radius (the half-diagonal) moves.
    pub profile_sigma: [f32; lens_head::PROFILE_POINTS],
}

type Plan = SimplePlan<TypedFact, Box<dyn TypedOp>, Graph<TypedFact, Box<dyn TypedOp>>>;

/// A loaded network. `Send + Sync`: threads share one estimator.
#[derive(Clone)]
pub struct Estimator {
    plan: Arc<Plan>,
    info: ModelInfo,
    head: Option<LensHead>,
}

impl core::fmt::Debug for Estimator {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Estimator")
            .field("info", &self.info)
            .field("lens_head", &self.head.is_some())
            .finish_non_exhaustive()
    }
}

const fn invalid_model(reason: &'static str) -> Error {
    Error::InvalidModel { reason }
}

impl Estimator {
    /// The model built into the crate, with its lens head ([`SHIPPED_HEAD`]).
    ///
    /// # Errors
    /// None expected; as [`Estimator::from_bytes`].
    pub fn shipped() -> Result<Estimator, Error> {
        Estimator::from_bytes(SHIPPED_MODEL)?.with_lens_head(SHIPPED_HEAD)
    }

    /// This estimator with a lens head (an ONNX file's bytes, as `training/train_head.py`
    /// writes them for this model): each estimate then reads the photo's lines
    /// ([`crate::refine::read_lens_u8`]) and the head replaces the network's k1, k2 and k3
    /// (and their sigmas) with what the lines and the network say together.
    ///
    /// # Errors
    /// [`Error::InvalidModel`] for a corrupt head, one made for another model (its
    /// `target_mean` and `target_scale`), or a model without a sigma output.
    pub fn with_lens_head(mut self, bytes: &[u8]) -> Result<Estimator, Error> {
        self.head = Some(LensHead::from_bytes(bytes, &self.info)?);
        Ok(self)
    }

    /// Whether estimates read the photo's lines through a lens head.
    #[must_use]
    pub fn has_lens_head(&self) -> bool {
        self.head.is_some()
    }

    /// Runs the lens head alone: the network's normalized outputs and sigmas (as
    /// [`Estimator::run_network_with_sigma`] gives them), the same `size` input, and a
    /// reading's [`LensReading::features`]. Returns what the head gives, or `None` for an
    /// estimator without a head.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a value that is not finite; [`Error::InvalidModel`]
    /// when the head fails.
    pub fn run_lens_head(
        &self,
        params: [f32; PARAMETER_COUNT],
        sigma: [f32; PARAMETER_COUNT],
        size: [f32; 2],
        lens: [f32; crate::refine::LENS_FEATURES],
    ) -> Result<Option<LensHeadOutput>, Error> {
        if !params
            .iter()
            .chain(&sigma)
            .chain(&size)
            .chain(&lens)
            .all(|v| v.is_finite())
        {
            return Err(Error::invalid("lens head input", "must be finite"));
        }
        self.head
            .as_ref()
            .map(|head| head.run(params, sigma, size, lens))
            .transpose()
    }

    /// Loads a model file.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when the file cannot be read; as
    /// [`Estimator::from_bytes`] otherwise.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Estimator, Error> {
        let bytes =
            std::fs::read(path).map_err(|_| Error::invalid("model_path", "cannot be read"))?;
        Estimator::from_bytes(&bytes)
    }

    /// Loads a model from the bytes of an ONNX file.
    ///
    /// # Errors
    /// [`Error::InvalidModel`] for a truncated or corrupt file, missing or malformed
    /// metadata, or inputs and outputs of the wrong rank or size.
    pub fn from_bytes(bytes: &[u8]) -> Result<Estimator, Error> {
        let onnx = tract_onnx::onnx();
        let proto = onnx
            .proto_model_for_read(&mut &bytes[..])
            .map_err(|_| invalid_model("not an ONNX file (truncated or corrupt)"))?;
        let mut info = read_metadata(&proto.metadata_props)?;
        check_declared_inputs(&proto, &info)?;
        let model = onnx
            .model_for_proto_model(&proto)
            .map_err(|_| invalid_model("the graph cannot be read"))?;
        if model.inputs.len() != 2 || !(1..=2).contains(&model.outputs.len()) {
            return Err(invalid_model(
                "needs two inputs (image, size) and one output (or two, with sigma)",
            ));
        }
        info.uncertainty = model.outputs.len() == 2;
        let (w, h) = (info.input_width as usize, info.input_height as usize);
        let typed = model
            .with_input_fact(0, f32::fact([1, 1, h, w]).into())
            .and_then(|m| m.with_input_fact(1, f32::fact([1, 2]).into()))
            .and_then(|m| m.into_optimized())
            .map_err(|_| {
                invalid_model(
                    "inputs are not image [1, 1, H, W] and size [1, 2] as the metadata says",
                )
            })?;
        for slot in 0..typed.outputs.len() {
            let output = typed
                .output_fact(slot)
                .map_err(|_| invalid_model("the output cannot be typed"))?;
            if output.shape.as_concrete() != Some(&[1, PARAMETER_COUNT][..]) {
                return Err(invalid_model("an output is not [1, 8]"));
            }
        }
        let plan = typed
            .into_runnable()
            .map_err(|_| invalid_model("the graph cannot be planned"))?;
        Ok(Estimator {
            plan: Arc::new(plan),
            info,
            head: None,
        })
    }

    /// What the model's metadata says.
    #[must_use]
    pub fn info(&self) -> &ModelInfo {
        &self.info
    }

    /// Predicts the camera of a photo given as 8-bit samples: `channels` 1 (gray), 3 (RGB)
    /// or 4 (RGBA), rows `stride` samples apart.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a bad layout or too small a buffer;
    /// [`Error::InvalidModel`] when the network fails or predicts a camera that cannot be
    /// (an H-FOV outside (0°, 180°), a non-finite value).
    pub fn estimate_u8(
        &self,
        pixels: &[u8],
        width: u32,
        height: u32,
        stride: usize,
        channels: u32,
    ) -> Result<Estimate, Error> {
        let (gray, size) = luma_from_u8(pixels, width, height, stride, channels)?;
        self.estimate_gray(&gray, size)
    }

    /// Predicts the camera of a photo as [`Estimator::estimate_u8`] does, then refines the
    /// prediction with the photo's straight lines ([`crate::refine`]). Where the lines do
    /// not suffice, the refined camera is the network's, and the refinement says why.
    ///
    /// # Errors
    /// As [`Estimator::estimate_u8`]; [`Error::InvalidArgument`] for bad options.
    pub fn estimate_refined_u8(
        &self,
        pixels: &[u8],
        width: u32,
        height: u32,
        stride: usize,
        channels: u32,
        options: &RefineOptions,
    ) -> Result<RefinedEstimate, Error> {
        let (gray, size) = luma_from_u8(pixels, width, height, stride, channels)?;
        self.refined_from_gray(&gray, size, options)
    }

    fn refined_from_gray(
        &self,
        gray: &[f32],
        size: ImageSize,
        options: &RefineOptions,
    ) -> Result<RefinedEstimate, Error> {
        // The reading and the refinement find the same curves where the photo is read at
        // its own size and the options find curves as the reading's defaults do: then once.
        if self.has_lens_head()
            && options.finds_curves_like(&RefineOptions::default())
            && reading_plane(gray, size).is_none()
        {
            options.validate()?;
            let curves = image_curves(gray, size, options);
            let network = self.estimate_reading(gray, size, || read_lens_curves(&curves, size))?;
            let refinement = refine_curves(&network.camera, &curves, size, options)?;
            return Ok(RefinedEstimate {
                network,
                refinement,
            });
        }
        let network = self.estimate_gray(gray, size)?;
        let refinement = refine_gray(&network.camera, gray, size, options)?;
        Ok(RefinedEstimate {
            network,
            refinement,
        })
    }

    /// [`Estimator::estimate_refined_u8`] for an `image` crate image.
    ///
    /// # Errors
    /// As [`Estimator::estimate_refined_u8`].
    pub fn estimate_refined_image(
        &self,
        image: &image::DynamicImage,
        options: &RefineOptions,
    ) -> Result<RefinedEstimate, Error> {
        let (gray, size) = luma_from_image(image)?;
        self.refined_from_gray(&gray, size, options)
    }

    /// Predicts the camera of a photo.
    ///
    /// # Errors
    /// As [`Estimator::estimate_u8`].
    pub fn estimate_image(&self, image: &image::DynamicImage) -> Result<Estimate, Error> {
        let (gray, size) = luma_from_image(image)?;
        self.estimate_gray(&gray, size)
    }

    /// Runs the network (without its lens head) on a prepared input: `image` is the model's
    /// `input_height × input_width` gray samples in `[0, 1]` (see [`preprocess`]), `size`
    /// the photo's size divided by the model's `size_scale`. Returns the raw (normalized)
    /// outputs.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] or [`Error::InvalidArgument`] when `image` does not hold
    /// exactly the input's samples or a value is not finite; [`Error::InvalidModel`] when the
    /// network fails.
    pub fn run_network(
        &self,
        image: &[f32],
        size: [f32; 2],
    ) -> Result<[f32; PARAMETER_COUNT], Error> {
        Ok(self.run_network_with_sigma(image, size)?.0)
    }

    /// [`Estimator::run_network`], with the `sigma` output of a model that has one.
    ///
    /// # Errors
    /// As [`Estimator::run_network`].
    pub fn run_network_with_sigma(
        &self,
        image: &[f32],
        size: [f32; 2],
    ) -> Result<([f32; PARAMETER_COUNT], Option<[f32; PARAMETER_COUNT]>), Error> {
        let (w, h) = (
            self.info.input_width as usize,
            self.info.input_height as usize,
        );
        if image.len() != w * h {
            return Err(Error::invalid(
                "image",
                "must hold input_width × input_height samples",
            ));
        }
        if !image.iter().chain(&size).all(|v| v.is_finite()) {
            return Err(Error::invalid("image", "must be finite"));
        }
        let tensor = tract_ndarray::Array4::from_shape_vec((1, 1, h, w), image.to_vec())
            .map_err(|_| invalid_model("input size mismatch"))?;
        let size_input = tract_ndarray::arr2(&[size]);
        let outputs = self
            .plan
            .run(tvec!(
                Tensor::from(tensor).into(),
                Tensor::from(size_input).into()
            ))
            .map_err(|_| invalid_model("the network failed to run"))?;
        let sigma = if outputs.len() > 1 {
            Some(output_row(&outputs, 1)?)
        } else {
            None
        };
        Ok((output_row(&outputs, 0)?, sigma))
    }

    /// The estimate from a luma plane (`f32` grey levels in `[0, 255]`).
    pub(crate) fn estimate_gray(&self, gray: &[f32], size: ImageSize) -> Result<Estimate, Error> {
        self.estimate_reading(gray, size, || lens_reading(gray, size))
    }

    /// What a lens head reads of an `image` crate image: its lines' reading
    /// ([`crate::refine::read_lens_image`]) as the estimator makes it, at up to 1280 px on
    /// the long side (larger photos box-filtered down). A head's training data
    /// (`examples/lens_features`) is read this way.
    ///
    /// # Errors
    /// As [`crate::refine::read_lens_image`].
    pub fn read_lens_image(image: &image::DynamicImage) -> Result<LensReading, Error> {
        let (gray, size) = luma_from_image(image)?;
        lens_reading(&gray, size)
    }

    /// [`Estimator::estimate_gray`], with the lines' reading (for a lens head) from `read`.
    fn estimate_reading(
        &self,
        gray: &[f32],
        size: ImageSize,
        read: impl FnOnce() -> Result<LensReading, Error>,
    ) -> Result<Estimate, Error> {
        let input = network_input(gray, size, &self.info);
        let s = self.info.size_scale;
        let size_input = [size.width() as f32 / s[0], size.height() as f32 / s[1]];
        let (mut raw, mut raw_sigma) = self.run_network_with_sigma(&input, size_input)?;
        let (mut lens, mut expected_error) = (None, None);
        if let (Some(head), Some(sigma)) = (&self.head, raw_sigma) {
            let reading = read()?;
            let out = head.run(raw, sigma, size_input, reading.features())?;
            let corner_sigma = f64::from(out.profile_sigma[lens_head::PROFILE_POINTS - 1]);
            let finite = out.params.iter().chain(&out.sigma).all(|v| v.is_finite());
            if !(finite && corner_sigma.is_finite() && corner_sigma > 0.0) {
                return Err(invalid_model("the lens head predicted a non-finite value"));
            }
            (raw, raw_sigma) = (out.params, Some(out.sigma));
            lens = Some(reading);
            let (w, h) = (f64::from(size.width()), f64::from(size.height()));
            expected_error = Some(EXPECTED_ERROR_SCALE * corner_sigma * 0.5 * w.hypot(h) / w);
        }
        let normalized = raw.map(f64::from);
        let parameters = self.info.normalization.denormalize(&normalized);
        let scale = self.info.normalization.scale;
        let sigma: Option<[f64; PARAMETER_COUNT]> =
            raw_sigma.map(|v| core::array::from_fn(|i| f64::from(v[i]) * scale[i]));
        if sigma.is_some_and(|v| !v.iter().all(|s| s.is_finite() && *s >= 0.0)) {
            return Err(invalid_model(
                "the network predicted a negative or non-finite sigma",
            ));
        }
        let predicted = parameters
            .to_camera(size)
            .map_err(|_| invalid_model("the network predicted an impossible camera"))?;
        let (camera, distortion_scale) = predicted.scaled_into_domain(size)?;
        Ok(Estimate {
            camera,
            size,
            parameters,
            distortion_scale,
            sigma,
            lens,
            expected_error,
        })
    }
}

/// The network's input: gray (ITU-R 601 luma, as PIL's `L`), box-filtered down (as PIL's `BOX`) to the
/// model's input size (or, for a letterbox model, to the largest size of the photo's aspect
/// that fits it, centred on mid-grey: see [`letterbox_placement`]), scaled to `[0, 1]`.
///
/// # Errors
/// [`Error::InvalidArgument`] for a bad layout or too short a buffer.
pub fn preprocess(
    pixels: &[u8],
    size: ImageSize,
    stride: usize,
    channels: u32,
    info: &ModelInfo,
) -> Result<Vec<f32>, Error> {
    let (gray, size) = luma_from_u8(pixels, size.width(), size.height(), stride, channels)?;
    Ok(network_input(&gray, size, info))
}

/// The grey level of a letterbox model's padding, in `[0, 1]`.
pub const LETTERBOX_PAD: f32 = 0.5;

/// Where a letterbox model puts a photo of `size` in its `input_width × input_height`
/// input: `(x, y, width, height)`, the photo scaled by `min(W/w, H/h)`, each side rounded
/// half up and at least 1, placed at the centre (offsets rounded down). `training/train.py`
/// does the same.
#[must_use]
pub fn letterbox_placement(size: ImageSize, info: &ModelInfo) -> (usize, usize, usize, usize) {
    let (w, h) = (f64::from(size.width()), f64::from(size.height()));
    let (ow, oh) = (info.input_width as usize, info.input_height as usize);
    let scale = (ow as f64 / w).min(oh as f64 / h);
    let side = |v: f64, max: usize| ((v * scale + 0.5).floor() as usize).clamp(1, max);
    let (cw, ch) = (side(w, ow), side(h, oh));
    ((ow - cw) / 2, (oh - ch) / 2, cw, ch)
}

/// A luma plane box-filtered down to the model's input, scaled to `[0, 1]`.
fn network_input(gray: &[f32], size: ImageSize, info: &ModelInfo) -> Vec<f32> {
    let (w, h) = (size.width() as usize, size.height() as usize);
    let (ow, oh) = (info.input_width as usize, info.input_height as usize);
    let (x0, y0, cw, ch) = if info.letterbox {
        letterbox_placement(size, info)
    } else {
        (0, 0, ow, oh)
    };
    // Each pass rounded to 8 bits as PIL's are.
    let plane = box_resize(gray, (w, h), (cw, ch), resize::pil_level);
    let mut out = vec![LETTERBOX_PAD; ow * oh];
    for (y, row) in plane.chunks_exact(cw).enumerate() {
        for (x, v) in row.iter().enumerate() {
            out[(y0 + y) * ow + x0 + x] = v / 255.0;
        }
    }
    out
}

/// The lens head's corner standard deviation is widened by this factor to make
/// [`Estimate::expected_error`]: trained on rendered images, the head is surer of itself
/// than it should be on re-imaged photographs and strong lenses. 1.9 is the smallest factor
/// that puts the actual error (the paper's figure for the image) within twice the expected
/// one on 95 % of the network starts of the tuning seeds 1 and 2 of `refine_starts`, the
/// issue's barrel lenses (corner 1-5 % of the width) and strong ones (6-9 %) together
/// (86 % at 1.3, the factor chosen for the previous head on the first family alone; 62-83 %
/// unscaled); on the held-out seeds 3 and 11 it puts 97 % of the first family there and
/// 93 % of the second (`models/README.md`).
const EXPECTED_ERROR_SCALE: f64 = 1.9;

/// The longest side, pixels, at which a photo's lines are read for the lens head: the
/// largest of the head's training images. A larger photo is box-filtered down to it
/// first, which keeps the reading (a corner displacement in fractions of the width) and
/// costs a fraction of the time.
const READING_MAX_SIDE: u32 = 1280;

/// The lines' reading of a luma plane for a lens head: at its own size up to
/// [`READING_MAX_SIDE`], box-filtered down to it beyond.
fn lens_reading(gray: &[f32], size: ImageSize) -> Result<LensReading, Error> {
    match reading_plane(gray, size) {
        Some((plane, smaller)) => read_lens_gray(&plane, smaller),
        None => read_lens_gray(gray, size),
    }
}

/// A luma plane larger than [`READING_MAX_SIDE`] box-filtered down to it (aspect kept),
/// with its size; `None` for one no larger.
fn reading_plane(gray: &[f32], size: ImageSize) -> Option<(Vec<f32>, ImageSize)> {
    let (w, h) = (size.width(), size.height());
    let longest = w.max(h);
    if longest <= READING_MAX_SIDE {
        return None;
    }
    let scale = f64::from(READING_MAX_SIDE) / f64::from(longest);
    let side = |v: u32| ((f64::from(v) * scale).round() as u32).max(1);
    let smaller = ImageSize::new(side(w), side(h)).ok()?;
    let (cw, ch) = (smaller.width() as usize, smaller.height() as usize);
    let out = box_resize(gray, (w as usize, h as usize), (cw, ch), |v| v);
    Some((out, smaller))
}

fn read_metadata(props: &[tract_onnx::pb::StringStringEntryProto]) -> Result<ModelInfo, Error> {
    let get = |key: &str| {
        props
            .iter()
            .find(|p| p.key == key)
            .map(|p| p.value.as_str())
    };
    let number = |key: &'static str, missing: &'static str, bad: &'static str| {
        get(key)
            .ok_or(invalid_model(missing))?
            .trim()
            .parse::<u32>()
            .ok()
            .filter(|v| (1..=8192).contains(v))
            .ok_or(invalid_model(bad))
    };
    let input_width = number(
        "input_width",
        "metadata input_width is missing",
        "metadata input_width is not a size",
    )?;
    let input_height = number(
        "input_height",
        "metadata input_height is missing",
        "metadata input_height is not a size",
    )?;
    let list = |key: &'static str, missing: &'static str, bad: &'static str| {
        let text = get(key).ok_or(invalid_model(missing))?;
        parse_number_list(text).ok_or(invalid_model(bad))
    };
    let size_scale = list(
        "size_scale",
        "metadata size_scale is missing",
        "metadata size_scale is not a list of two positive numbers",
    )?;
    let [sw, sh] = size_scale[..] else {
        return Err(invalid_model(
            "metadata size_scale is not a list of two positive numbers",
        ));
    };
    if !(sw > 0.0 && sh > 0.0) {
        return Err(invalid_model(
            "metadata size_scale is not a list of two positive numbers",
        ));
    }
    let order = get("output_order").ok_or(invalid_model("metadata output_order is missing"))?;
    let names: Vec<&str> = order
        .trim_matches(|c| c == '[' || c == ']')
        .split(',')
        .map(|s| s.trim().trim_matches('"'))
        .collect();
    if names != PARAMETER_NAMES {
        return Err(invalid_model(
            "metadata output_order is not the estimator's order",
        ));
    }
    let eight = |key: &'static str, missing: &'static str, bad: &'static str| {
        let v = list(key, missing, bad)?;
        <[f64; PARAMETER_COUNT]>::try_from(v).map_err(|_| invalid_model(bad))
    };
    let normalization = ParameterNormalization {
        mean: eight(
            "target_mean",
            "metadata target_mean is missing",
            "metadata target_mean is not eight numbers",
        )?,
        scale: eight(
            "target_scale",
            "metadata target_scale is missing",
            "metadata target_scale is not eight numbers",
        )?,
    };
    normalization
        .validate()
        .map_err(|_| invalid_model("metadata target_scale must be positive and finite"))?;
    Ok(ModelInfo {
        input_width,
        input_height,
        size_scale: [sw as f32, sh as f32],
        normalization,
        backbone: get("backbone").map(str::to_owned),
        uncertainty: false,
        letterbox: match get("resize").map(str::trim) {
            None | Some("squash") => false,
            Some("letterbox") => true,
            Some(_) => {
                return Err(invalid_model(
                    "metadata resize is neither squash nor letterbox",
                ))
            }
        },
    })
}

/// The graph's own input declarations must agree with the metadata where they are
/// concrete: image `[1, 1, input_height, input_width]`, size `[1, 2]`.
fn check_declared_inputs(
    proto: &tract_onnx::pb::ModelProto,
    info: &ModelInfo,
) -> Result<(), Error> {
    use tract_onnx::pb::tensor_shape_proto::dimension::Value as Dim;
    use tract_onnx::pb::type_proto::Value as Type;
    let graph = proto
        .graph
        .as_ref()
        .ok_or(invalid_model("the file has no graph"))?;
    let initializers: Vec<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
    let inputs: Vec<_> = graph
        .input
        .iter()
        .filter(|i| !initializers.contains(&i.name.as_str()))
        .collect();
    if inputs.len() != 2 {
        return Err(invalid_model(
            "needs two inputs (image, size) and one output",
        ));
    }
    let expected: [&[i64]; 2] = [
        &[
            1,
            1,
            i64::from(info.input_height),
            i64::from(info.input_width),
        ],
        &[1, 2],
    ];
    for (input, want) in inputs.iter().zip(expected) {
        let Some(Type::TensorType(tensor)) = input.r#type.as_ref().and_then(|t| t.value.as_ref())
        else {
            continue;
        };
        let Some(shape) = &tensor.shape else { continue };
        let fits = shape.dim.len() == want.len()
            && shape
                .dim
                .iter()
                .zip(want)
                .enumerate()
                .all(|(axis, (d, w))| {
                    match &d.value {
                        Some(Dim::DimValue(v)) => v == w,
                        // A symbolic batch axis is fine; the others must be fixed.
                        Some(Dim::DimParam(_)) | None => axis == 0,
                    }
                });
        if !fits {
            return Err(invalid_model(
                "inputs are not image [1, 1, H, W] and size [1, 2] as the metadata says",
            ));
        }
    }
    Ok(())
}

/// `[1.0, 2.5e-3, ...]` (a JSON list of numbers) into numbers; `None` if malformed.
/// Output `slot` of a run, a `[1, N]` row.
fn output_row<const N: usize>(outputs: &TVec<TValue>, slot: usize) -> Result<[f32; N], Error> {
    let view = outputs[slot]
        .to_array_view::<f32>()
        .map_err(|_| invalid_model("an output is not f32"))?;
    let mut out = [0f32; N];
    for (value, got) in out.iter_mut().zip(view.iter()) {
        *value = *got;
    }
    Ok(out)
}

fn parse_number_list(text: &str) -> Option<Vec<f64>> {
    let inner = text.trim().strip_prefix('[')?.strip_suffix(']')?;
    inner
        .split(',')
        .map(|s| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_lists_parse_strictly() {
        assert_eq!(parse_number_list("[1, 2.5e-3]"), Some(vec![1.0, 2.5e-3]));
        assert_eq!(parse_number_list("1, 2"), None);
        assert_eq!(parse_number_list("[1, x]"), None);
        assert_eq!(parse_number_list("[1, NaN]"), None);
    }

    #[test]
    fn a_letterbox_keeps_the_aspect_and_pads_with_mid_grey() {
        let mut info = Estimator::shipped().unwrap().info().clone();
        info.input_width = 192;
        info.input_height = 108;
        info.letterbox = true;
        let at = |w, h| letterbox_placement(ImageSize::new(w, h).unwrap(), &info);
        assert_eq!(at(640, 480), (24, 0, 144, 108));
        assert_eq!(at(1920, 1080), (0, 0, 192, 108));
        assert_eq!(at(480, 640), (55, 0, 81, 108));
        assert_eq!(at(4000, 10), (0, 53, 192, 1));
        // A 4:3 photo, left half black and right half white: the content keeps the edge in
        // its middle, the bars are mid-grey.
        let size = ImageSize::new(640, 480).unwrap();
        let gray: Vec<f32> = (0..640 * 480)
            .map(|i| if i % 640 < 320 { 0.0 } else { 255.0 })
            .collect();
        let input = network_input(&gray, size, &info);
        let row = &input[50 * 192..51 * 192];
        assert!(row[..24]
            .iter()
            .chain(&row[168..])
            .all(|&v| v == LETTERBOX_PAD));
        assert!(row[24..96].iter().all(|&v| v == 0.0), "{:?}", &row[24..100]);
        assert!(row[96..168].iter().all(|&v| v == 1.0));
        // Squashed, the same photo fills the width.
        info.letterbox = false;
        let squashed = network_input(&gray, size, &info);
        assert_eq!(squashed[50 * 192], 0.0);
        assert_eq!(squashed[50 * 192 + 191], 1.0);
    }
}
