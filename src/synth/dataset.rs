//! The dataset recipe: per image, a camera, a scene, a render and post-processing, each
//! from its own seeded stream of `(seed, index)`, so any shard reproduces any image.

use core::ops::Range;

use image::RgbImage;

use super::cameras::CameraRanges;
use super::random::Rng;
use super::render::{RenderOptions, Scene};
use super::views::{PhotoArtifacts, View};
use super::Degradation;
use crate::remap::ImageMut;
use crate::{Camera, Error, ImageSize};

/// Which part of the dataset an image belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Split {
    /// Training data (70 %).
    Train,
    /// Validation data (15 %).
    Val,
    /// Held-out test data (15 %).
    Test,
}

impl Split {
    /// `"train"`, `"val"` or `"test"`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
}

/// Everything that decides a dataset besides the textures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DatasetConfig {
    /// Output size of every image.
    pub size: ImageSize,
    /// The dataset's seed.
    pub seed: u64,
    /// Where cameras come from.
    pub cameras: CameraRanges,
    /// Rays per pixel, noise, view distance.
    pub render: RenderOptions,
    /// Share of images blurred after rendering (a soft lens or focus), in `[0, 1]`.
    pub blur_share: f32,
    /// Largest Gaussian blur σ of those, pixels.
    pub max_blur_sigma: f32,
    /// Share of images that re-image a photograph ([`View::photo`]: a random crop, scale
    /// and turn of one of the photos passed to [`DatasetConfig::sample_with_photos`])
    /// instead of rendering a street, in `[0, 1]`. Cameras whose valid domain ends within
    /// 2 px of the image show a street.
    pub photo_share: f64,
    /// Share of images given a camera pipeline's artifacts ([`PhotoArtifacts::random`]:
    /// vignetting, noise, a thin dark frame, JPEG), in `[0, 1]`.
    pub artifact_share: f64,
    /// Share of images that show a planar chessboard at a random pose across 30-80 % of
    /// the width ([`View::chessboard`]), in front of one of the photos as a wall, instead
    /// of a street or a photo view, in `[0, 1]`: the calibration target the refinement
    /// and the network are judged on. Drawn before [`DatasetConfig::photo_share`].
    pub board_share: f64,
}

impl DatasetConfig {
    /// The paper's recipe at `size` for `seed`: default camera ranges and render options,
    /// a third of the images blurred by σ up to 1 px, streets only, no artifacts.
    #[must_use]
    pub fn new(size: ImageSize, seed: u64) -> DatasetConfig {
        DatasetConfig {
            size,
            seed,
            cameras: CameraRanges::default(),
            render: RenderOptions::default(),
            blur_share: 1.0 / 3.0,
            max_blur_sigma: 1.0,
            photo_share: 0.0,
            artifact_share: 0.0,
            board_share: 0.0,
        }
    }

    /// The split of image `index`: 70 / 15 / 15 by a hash of the seed and index.
    #[must_use]
    pub fn split_of(&self, index: u64) -> Split {
        let u = Rng::stream(self.seed, index, STREAM_SPLIT).unit();
        if u < 0.70 {
            Split::Train
        } else if u < 0.85 {
            Split::Val
        } else {
            Split::Test
        }
    }

    /// The camera of image `index` (drawing it is cheap; no rendering).
    ///
    /// # Errors
    /// As [`CameraRanges::validate`]; [`Error::OutOfDomain`] when no valid camera was
    /// found in [`super::MAX_CAMERA_ATTEMPTS`] draws.
    pub fn camera_of(&self, index: u64) -> Result<Camera<f64>, Error> {
        self.cameras
            .sample(self.size, &mut Rng::stream(self.seed, index, STREAM_CAMERA))
    }

    /// Renders image `index`. `textures` are photos for some facades (may be empty); the
    /// same config, index and textures give the same bytes on every machine.
    ///
    /// # Errors
    /// As [`DatasetConfig::camera_of`] and [`Scene::render`]; [`Error::InvalidArgument`]
    /// for a blur share outside `[0, 1]` or a negative or non-finite blur σ.
    pub fn sample(&self, index: u64, textures: &[RgbImage]) -> Result<Sample, Error> {
        self.sample_with_photos(index, textures, &[])
    }

    /// Renders image `index` as [`DatasetConfig::sample`] does, re-imaging one of `photos`
    /// for a [`DatasetConfig::photo_share`] of the images, and showing a chessboard in
    /// front of one for a [`DatasetConfig::board_share`].
    ///
    /// # Errors
    /// As [`DatasetConfig::sample`]; [`Error::InvalidArgument`] for a photo, board or
    /// artifact share outside `[0, 1]`, or a positive photo or board share without photos.
    pub fn sample_with_photos(
        &self,
        index: u64,
        textures: &[RgbImage],
        photos: &[RgbImage],
    ) -> Result<Sample, Error> {
        if !(0.0..=1.0).contains(&self.blur_share) {
            return Err(Error::invalid("blur_share", "must be in [0, 1]"));
        }
        for (name, share) in [
            ("photo_share", self.photo_share),
            ("artifact_share", self.artifact_share),
            ("board_share", self.board_share),
        ] {
            if !(0.0..=1.0).contains(&share) {
                return Err(Error::invalid(name, "must be in [0, 1]"));
            }
        }
        if (self.photo_share > 0.0 || self.board_share > 0.0) && photos.is_empty() {
            return Err(Error::invalid(
                "photos",
                "a positive photo_share or board_share needs photos",
            ));
        }
        crate::error::ensure_finite("max_blur_sigma", self.max_blur_sigma)?;
        let camera = self.camera_of(index)?;
        let noise_seed = Rng::stream(self.seed, index, STREAM_NOISE)
            .inner()
            .next_u64();
        // Only a positive share draws here, so the street-only recipe keeps its streams.
        let mut photo = Rng::stream(self.seed, index, STREAM_PHOTO);
        // A photo or board view undistorts the pixels' outer edges too: cameras whose valid
        // domain ends right at the image's pixel centres show a street instead.
        let photo_fits = camera.covers_with_margin(self.size, PHOTO_DOMAIN_SLACK_PX);
        // Only a positive share draws here too, so recipes without boards keep theirs.
        let mut board = Rng::stream(self.seed, index, STREAM_BOARD);
        let mut image = if self.board_share > 0.0 && board.unit() < self.board_share && photo_fits {
            let wall = photos[board.below(photos.len() as u32) as usize].clone();
            let coverage = board.uniform_f64(0.3, 0.8);
            View::chessboard(camera, self.size, coverage, wall, board.inner().next_u64())?
                .render()?
        } else if self.photo_share > 0.0 && photo.unit() < self.photo_share && photo_fits {
            let chosen = photos[photo.below(photos.len() as u32) as usize].clone();
            View::photo(camera, self.size, chosen, photo.inner().next_u64())?.render()?
        } else {
            let scene = Scene::random(&mut Rng::stream(self.seed, index, STREAM_SCENE));
            scene.render(&camera, self.size, &self.render, textures, noise_seed)?
        };
        let mut post = Rng::stream(self.seed, index, STREAM_POST);
        if post.unit() < f64::from(self.blur_share) && self.max_blur_sigma > 0.0 {
            let sigma = post.uniform(0.3, 1.0) * self.max_blur_sigma;
            let (width, height) = image.dimensions();
            let view = ImageMut {
                data: &mut image,
                width,
                height,
                stride: width as usize * 3,
                channels: 3,
            };
            Degradation::GaussianBlur { sigma }.apply(&mut { view }, post.inner())?;
        }
        // Optics first, then the camera's pipeline.
        if self.artifact_share > 0.0 && photo.unit() < self.artifact_share {
            let mut seeds = Rng::stream(self.seed, index, STREAM_ARTIFACTS);
            let artifacts = PhotoArtifacts::random(seeds.inner().next_u64());
            image = artifacts.apply(&image, seeds.inner().next_u64())?;
        }
        Ok(Sample {
            index,
            image,
            camera,
            split: self.split_of(index),
        })
    }
}

const STREAM_CAMERA: u64 = 1;
const STREAM_SCENE: u64 = 2;
const STREAM_NOISE: u64 = 3;
const STREAM_POST: u64 = 4;
const STREAM_SPLIT: u64 = 5;
const STREAM_PHOTO: u64 = 6;
/// Pixels around the image a camera's valid domain must hold for a photo view.
const PHOTO_DOMAIN_SLACK_PX: u32 = 2;
const STREAM_ARTIFACTS: u64 = 7;
const STREAM_BOARD: u64 = 8;

/// One generated image and its label.
#[derive(Clone, Debug)]
pub struct Sample {
    /// Its index in the dataset.
    pub index: u64,
    /// The rendered, distorted image.
    pub image: RgbImage,
    /// The camera it was rendered with: the label.
    pub camera: Camera<f64>,
    /// Train, val or test.
    pub split: Split,
}

/// The indices shard `shard` of `shards` generates out of `count`: contiguous, in order,
/// sizes differing by at most one, so the shards' outputs concatenated in shard order are
/// the whole dataset.
///
/// # Errors
/// [`Error::InvalidArgument`] when `shards` is zero or `shard >= shards`.
pub fn shard_range(count: u64, shard: u64, shards: u64) -> Result<Range<u64>, Error> {
    if shards == 0 || shard >= shards {
        return Err(Error::invalid("shard", "needs 0 <= shard < shards"));
    }
    let bound = |s: u64| ((u128::from(count) * u128::from(s)) / u128::from(shards)) as u64;
    Ok(bound(shard)..bound(shard + 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_tile_the_range() {
        for (count, shards) in [(0, 1), (10, 3), (7, 7), (5, 8), (1000, 13)] {
            let mut next = 0;
            for s in 0..shards {
                let r = shard_range(count, s, shards).unwrap();
                assert_eq!(r.start, next);
                assert!(r.end - r.start <= count / shards + 1);
                next = r.end;
            }
            assert_eq!(next, count);
        }
        assert!(shard_range(10, 3, 3).is_err());
        assert!(shard_range(10, 0, 0).is_err());
    }
}
