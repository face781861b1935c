//! Sparse mesh tables, as ISP warp blocks and firmware consume them.
//!
//! A mesh samples the undistortion map (see [`Camera::undistort_map`]) at the vertices of a
//! grid of step `2^m` output pixels: vertex `(i, j)` holds the source position of output pixel
//! `(i·2^m, j·2^m)`, for `i` in `0..=⌈width / 2^m⌉` and `j` in `0..=⌈height / 2^m⌉` (one
//! vertex beyond the last pixel, so every pixel has four vertices around it). Between
//! vertices the hardware, and [`remap_mesh`], interpolates bilinearly.
//!
//! Three encodings, each with its size known before filling ([`MeshGrid::of`] is `const`):
//!
//! | format | element | a vertex | a row |
//! |---|---|---|---|
//! | [`MeshFormat::F32`] | `f32` | absolute `x, y` (2 elements) | `2·cols` elements |
//! | [`MeshFormat::TiLdc`] | `i16` | offset from its output pixel, S16Q3 (1/8 px): `x, y` | padded to 16 bytes: `8·⌈cols/4⌉` elements |
//! | [`MeshFormat::Dw100`] | `u32` | absolute UQ12.4 (1/16 px): `x` in bits 0-15, `y` in 16-31 | `cols` elements; always `m = 4` |
//!
//! Elements are stored in the target's byte order (little-endian on every supported ISP).
//! Values beyond an encoding's range saturate.
//!
//! Layer: the tables. Uses the core and [`remap`](mod@crate::remap)'s image views.

use crate::error::{ensure_capacity, Error};
use crate::maps::OutputCamera;
use crate::remap::{
    remap_with, Border, ImageMut, ImageRef, Interpolation, Lines, Positions, Sample,
    SourcePositions, SEGMENT,
};
use crate::{Camera, ImageSize, Real};

/// The vertex grid of a mesh: `cols × rows` vertices, `2^step_log2` pixels apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshGrid {
    /// `m`: vertices are `2^m` output pixels apart.
    pub step_log2: u32,
    /// Vertices per row: `⌈width / 2^m⌉ + 1`.
    pub cols: u32,
    /// Vertex rows: `⌈height / 2^m⌉ + 1`.
    pub rows: u32,
}

/// Largest supported `m` (vertices 1024 px apart).
pub const MAX_STEP_LOG2: u32 = 10;

/// The DW100's block size is `2^4 = 16` pixels.
pub const DW100_STEP_LOG2: u32 = 4;

impl MeshGrid {
    /// The grid for a `width × height` output and a step of `2^step_log2`, as a `const fn` so
    /// that firmware can size static tables:
    ///
    /// ```
    /// use brown_conrady::mesh::{MeshFormat, MeshGrid};
    /// const GRID: MeshGrid = MeshGrid::of(1920, 1080, 4);
    /// static mut TABLE: [u32; GRID.table_len(MeshFormat::Dw100)] = [0; GRID.table_len(MeshFormat::Dw100)];
    /// assert_eq!(GRID.vertices(), 121 * 69);
    /// ```
    ///
    /// Run-time code should use [`MeshGrid::new`], which checks its arguments.
    #[must_use]
    pub const fn of(width: u32, height: u32, step_log2: u32) -> MeshGrid {
        let step = 1u32 << (step_log2 % 32);
        MeshGrid {
            step_log2,
            cols: width.div_ceil(step) + 1,
            rows: height.div_ceil(step) + 1,
        }
    }

    /// [`MeshGrid::of`], checked.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for `step_log2 > MAX_STEP_LOG2`.
    pub fn new(size: ImageSize, step_log2: u32) -> Result<MeshGrid, Error> {
        if step_log2 > MAX_STEP_LOG2 {
            return Err(Error::invalid("step_log2", "must be at most 10"));
        }
        Ok(MeshGrid::of(size.width(), size.height(), step_log2))
    }

    /// [`MeshGrid::new`] for a table of `format`, whose hardware may fix the step: a DW100
    /// mesh has 16-pixel blocks ([`DW100_STEP_LOG2`]).
    ///
    /// # Errors
    /// As [`MeshGrid::new`], and [`Error::InvalidArgument`] for a DW100 step other than 4.
    pub fn for_format(
        size: ImageSize,
        step_log2: u32,
        format: MeshFormat,
    ) -> Result<MeshGrid, Error> {
        check_step(step_log2, format, "step_log2")?;
        MeshGrid::new(size, step_log2)
    }

    /// Vertex count, `cols · rows`.
    #[must_use]
    pub const fn vertices(&self) -> usize {
        self.cols as usize * self.rows as usize
    }

    /// Elements of one table row in `format`.
    #[must_use]
    pub const fn row_len(&self, format: MeshFormat) -> usize {
        match format {
            MeshFormat::F32 => 2 * self.cols as usize,
            // 4 bytes a vertex, rows padded to 16 bytes = 8 i16.
            MeshFormat::TiLdc => (self.cols as usize).div_ceil(4) * 8,
            MeshFormat::Dw100 => self.cols as usize,
        }
    }

    /// Elements of the whole table in `format`.
    #[must_use]
    pub const fn table_len(&self, format: MeshFormat) -> usize {
        self.row_len(format) * self.rows as usize
    }

    fn step<T: Real>(&self) -> T {
        T::from_u32(1u32 << self.step_log2)
    }
}

/// A mesh table's encoding; see the module documentation for the layouts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// `f32` absolute positions.
    F32,
    /// TI LDC: `i16` S16Q3 offsets, rows padded to 16 bytes.
    TiLdc,
    /// NXP i.MX8MP DW100: `u32` UQ12.4 absolute positions, 16×16 blocks.
    Dw100,
}

/// Fails for a step that `format`'s hardware does not have (DW100: 16-pixel blocks only),
/// naming the argument `name`.
fn check_step(step_log2: u32, format: MeshFormat, name: &'static str) -> Result<(), Error> {
    if format == MeshFormat::Dw100 && step_log2 != DW100_STEP_LOG2 {
        return Err(Error::invalid(
            name,
            "a DW100 mesh has 16-pixel blocks (step_log2 = 4)",
        ));
    }
    Ok(())
}

/// A filled mesh table and its grid, ready to sample.
#[derive(Clone, Copy, Debug)]
pub enum Mesh<'a> {
    /// See [`MeshFormat::F32`].
    F32(MeshGrid, &'a [f32]),
    /// See [`MeshFormat::TiLdc`].
    TiLdc(MeshGrid, &'a [i16]),
    /// See [`MeshFormat::Dw100`].
    Dw100(MeshGrid, &'a [u32]),
}

impl Mesh<'_> {
    /// The grid.
    #[must_use]
    pub fn grid(&self) -> MeshGrid {
        match *self {
            Mesh::F32(g, _) | Mesh::TiLdc(g, _) | Mesh::Dw100(g, _) => g,
        }
    }

    /// Checks the table length against the grid.
    fn validate(&self) -> Result<(), Error> {
        let (format, len) = match self {
            Mesh::F32(_, t) => (MeshFormat::F32, t.len()),
            Mesh::TiLdc(_, t) => (MeshFormat::TiLdc, t.len()),
            Mesh::Dw100(g, t) => {
                check_step(g.step_log2, MeshFormat::Dw100, "mesh")?;
                (MeshFormat::Dw100, t.len())
            }
        };
        if self.grid().step_log2 > MAX_STEP_LOG2 {
            return Err(Error::invalid("step_log2", "must be at most 10"));
        }
        ensure_capacity(self.grid().table_len(format), len)
    }

    /// The source position stored at vertex `(col, row)`, decoded to pixels.
    #[inline(always)]
    fn vertex(&self, col: usize, row: usize) -> (f32, f32) {
        match *self {
            Mesh::F32(g, t) => {
                let i = row * g.row_len(MeshFormat::F32) + 2 * col;
                (t[i], t[i + 1])
            }
            Mesh::TiLdc(g, t) => {
                let i = row * g.row_len(MeshFormat::TiLdc) + 2 * col;
                let step = (1u32 << g.step_log2) as f32;
                (
                    col as f32 * step + f32::from(t[i]) / 8.0,
                    row as f32 * step + f32::from(t[i + 1]) / 8.0,
                )
            }
            Mesh::Dw100(g, t) => {
                let e = t[row * g.row_len(MeshFormat::Dw100) + col];
                ((e & 0xFFFF) as f32 / 16.0, (e >> 16) as f32 / 16.0)
            }
        }
    }
}

/// Vertex columns a segment of [`SEGMENT`] pixels spans, at most (step 1).
const SEGMENT_COLUMNS: usize = SEGMENT + 2;

/// The vertices of one segment of one band of vertex rows, decoded once and reused for
/// every output row of the band (`remap_with` visits rows band by band), and the lines of
/// the row being filled.
struct SegmentVertices {
    /// `(vertex row, first vertex column)` of what is decoded, if anything.
    key: Option<(usize, usize)>,
    /// The x and y of the vertices of the band's top row, and from there to the bottom
    /// row's (`bottom − top`).
    top: [[f32; SEGMENT_COLUMNS]; 2],
    rise: [[f32; SEGMENT_COLUMNS]; 2],
    /// For the row being filled, x and y: the position at each vertex column (blended
    /// between the two vertex rows), and the step per pixel from it to the next.
    starts: [[f32; SEGMENT_COLUMNS]; 2],
    steps: [[f32; SEGMENT_COLUMNS]; 2],
}

impl SegmentVertices {
    fn new() -> Self {
        let zero = [[0.0; SEGMENT_COLUMNS]; 2];
        SegmentVertices {
            key: None,
            top: zero,
            rise: zero,
            starts: zero,
            steps: zero,
        }
    }

    /// The lines of output pixels `u0..u0 + len` of row `v` into `starts` and `steps`:
    /// the two vertex rows around `v` blended once per vertex column. Returns the first
    /// vertex column and how many there are (one beyond the last block).
    fn lines(&mut self, mesh: &Mesh<'_>, v: usize, u0: usize, len: usize) -> (usize, usize) {
        let m = mesh.grid().step_log2;
        let step = 1usize << m;
        let scale = 1.0 / step as f32;
        let (row, fv) = (v >> m, (v & (step - 1)) as f32 * scale);
        let (first_col, last_col) = (u0 >> m, (u0 + len.max(1) - 1) >> m);
        let columns = last_col + 2 - first_col;
        if self.key != Some((row, first_col)) {
            for (k, col) in (first_col..first_col + columns).enumerate() {
                let (top, bottom) = (mesh.vertex(col, row), mesh.vertex(col, row + 1));
                [self.top[0][k], self.top[1][k]] = [top.0, top.1];
                [self.rise[0][k], self.rise[1][k]] = [bottom.0 - top.0, bottom.1 - top.1];
            }
            self.key = Some((row, first_col));
        }
        for axis in 0..2 {
            let (top, rise) = (&self.top[axis][..columns], &self.rise[axis][..columns]);
            let blend = |k: usize| top[k] + rise[k] * fv;
            for (k, s) in self.starts[axis][..columns].iter_mut().enumerate() {
                *s = blend(k);
            }
            // The steps `(r − l)·scale` from the vertices again rather than read back from
            // `starts` (reading the values just stored, one element on, stalled on the
            // stores: a quarter of the time of the function that did it).
            for (k, d) in self.steps[axis][..columns - 1].iter_mut().enumerate() {
                *d = (blend(k + 1) - blend(k)) * scale;
            }
        }
        (first_col, columns)
    }

    /// The source positions of output pixels `u0..u0 + xs.len()` of row `v`: the lines of
    /// the row, stepped along it.
    fn row_sources(
        &mut self,
        mesh: &Mesh<'_>,
        v: usize,
        u0: usize,
        xs: &mut [f32],
        ys: &mut [f32],
    ) {
        let m = mesh.grid().step_log2;
        let step = 1usize << m;
        let (first_col, _) = self.lines(mesh, v, u0, xs.len());
        let lines = |axis: usize| (&self.starts[axis][..], &self.steps[axis][..]);
        // Segments start on a block boundary (`SEGMENT` is a multiple of every step up to
        // 2^7); the common steps get blocks of a fixed length, which vectorize without
        // bounds checks.
        let first = u0 & (step - 1);
        if first == 0 && (2..=4).contains(&m) {
            fill_row(m, xs, lines(0));
            fill_row(m, ys, lines(1));
            return;
        }
        let end = u0 + xs.len();
        let mut u = u0;
        while u < end {
            let col = u >> m;
            let block_end = ((col + 1) << m).min(end);
            let k = col - first_col;
            let range = u - u0..block_end - u0;
            let at = |axis: usize| (self.starts[axis][k], self.steps[axis][k]);
            fill_block(&mut xs[range.clone()], at(0), u & (step - 1));
            fill_block(&mut ys[range], at(1), u & (step - 1));
            u = block_end;
        }
    }
}

/// A mesh's source positions for the remap loop, rows from `first` on.
struct MeshRows<'a, 'm> {
    mesh: &'a Mesh<'m>,
    first: usize,
    vertices: SegmentVertices,
}

impl SourcePositions for MeshRows<'_, '_> {
    #[inline(always)]
    fn segment<'a>(
        &'a mut self,
        v: usize,
        u0: usize,
        xs: &'a mut [f32],
        ys: &'a mut [f32],
    ) -> (&'a [f32], &'a [f32]) {
        self.vertices
            .row_sources(self.mesh, self.first + v, u0, xs, ys);
        (xs, ys)
    }

    /// The row's lines, for blocks of eight pixels or more (each group of eight then lies
    /// in one block).
    #[inline(always)]
    fn direct(
        &mut self,
        v: usize,
        u0: usize,
        len: usize,
        last: (u32, u32),
    ) -> Option<Positions<'_>> {
        let step_log2 = self.mesh.grid().step_log2;
        let offset = u0 & ((1 << step_log2) - 1);
        if step_log2 < 3 || !offset.is_multiple_of(8) {
            return None;
        }
        let (_, columns) = self.vertices.lines(self.mesh, self.first + v, u0, len);
        let axis = |a: usize| {
            (
                &self.vertices.starts[a][..columns],
                &self.vertices.steps[a][..columns],
            )
        };
        Some(Positions::Lines(Lines {
            x: axis(0),
            y: axis(1),
            step_log2,
            offset,
            len,
            last,
        }))
    }
}

/// One coordinate of a row of whole blocks of `2^m` pixels (`m` 2, 3 or 4; a last block
/// may be shorter) from its lines: block `k` from `starts[k]` by `steps[k]` a pixel.
#[inline(always)]
fn fill_row(m: u32, values: &mut [f32], lines: (&[f32], &[f32])) {
    match m {
        2 => fill_blocks::<4>(values, lines),
        3 => fill_blocks::<8>(values, lines),
        _ => fill_blocks::<16>(values, lines),
    }
}

/// [`fill_row`] for blocks of `STEP` pixels.
#[inline(always)]
fn fill_blocks<const STEP: usize>(values: &mut [f32], (starts, steps): (&[f32], &[f32])) {
    let (blocks, tail) = values.as_chunks_mut::<STEP>();
    let whole = blocks.len();
    for ((block, &start), &step) in blocks.iter_mut().zip(starts).zip(steps) {
        fill_block(block, (start, step), 0);
    }
    if !tail.is_empty() {
        fill_block(tail, (starts[whole], steps[whole]), 0);
    }
}

/// `value = start + step·t` for `t = first, first + 1, ...`.
#[inline(always)]
fn fill_block(values: &mut [f32], (start, step): (f32, f32), first: usize) {
    for (j, value) in values.iter_mut().enumerate() {
        // i32 converts to f32 in one (vector) instruction.
        let t = (first + j) as i32 as f32;
        *value = start + step * t;
    }
}

impl<T: Real> Camera<T> {
    /// Calls `write(col, row, u, v)` with the exact source position of every vertex.
    fn for_each_vertex(
        &self,
        output: &OutputCamera<T>,
        grid: MeshGrid,
        mut write: impl FnMut(usize, usize, T, T),
    ) -> Result<(), Error> {
        let ray = output.pixel_to_ray()?;
        let step: T = grid.step();
        for row in 0..grid.rows as usize {
            for col in 0..grid.cols as usize {
                let (u, v) =
                    self.source_of(&ray, T::from_usize(col) * step, T::from_usize(row) * step);
                write(col, row, u, v);
            }
        }
        Ok(())
    }

    /// Fills an `f32` mesh (see the module documentation) for an undistorted output of `size`
    /// seen by `output`, with vertices `2^step_log2` pixels apart. `table` must hold
    /// `MeshGrid::new(size, step_log2)?.table_len(MeshFormat::F32)` elements.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a bad size, step or output camera;
    /// [`Error::BufferTooSmall`] for a short table (nothing is written then).
    pub fn mesh_f32(
        &self,
        output: &OutputCamera<T>,
        size: ImageSize,
        step_log2: u32,
        table: &mut [f32],
    ) -> Result<MeshGrid, Error> {
        let grid = MeshGrid::new(size, step_log2)?;
        ensure_capacity(grid.table_len(MeshFormat::F32), table.len())?;
        let row_len = grid.row_len(MeshFormat::F32);
        self.for_each_vertex(output, grid, |c, r, u, v| {
            table[r * row_len + 2 * c] = u.to_f32();
            table[r * row_len + 2 * c + 1] = v.to_f32();
        })?;
        Ok(grid)
    }

    /// Fills a TI LDC mesh (S16Q3 offsets from the output pixel, rows padded to 16 bytes
    /// with zeros); as [`Camera::mesh_f32`] otherwise.
    ///
    /// # Errors
    /// As [`Camera::mesh_f32`].
    pub fn mesh_ti_ldc(
        &self,
        output: &OutputCamera<T>,
        size: ImageSize,
        step_log2: u32,
        table: &mut [i16],
    ) -> Result<MeshGrid, Error> {
        let grid = MeshGrid::new(size, step_log2)?;
        let len = grid.table_len(MeshFormat::TiLdc);
        ensure_capacity(len, table.len())?;
        output.pixel_to_ray()?;
        table[..len].fill(0);
        let row_len = grid.row_len(MeshFormat::TiLdc);
        let step: T = grid.step();
        let q3 = |offset: T| quantize(offset * T::from_u32(8), -32768.0, 32767.0) as i16;
        self.for_each_vertex(output, grid, |c, r, u, v| {
            table[r * row_len + 2 * c] = q3(u - T::from_usize(c) * step);
            table[r * row_len + 2 * c + 1] = q3(v - T::from_usize(r) * step);
        })?;
        Ok(grid)
    }

    /// Fills an NXP DW100 mesh (UQ12.4 absolute positions, 16×16 blocks, so `m = 4`);
    /// positions outside `[0, 4095.9375]` saturate. As [`Camera::mesh_f32`] otherwise.
    ///
    /// # Errors
    /// As [`Camera::mesh_f32`].
    pub fn mesh_dw100(
        &self,
        output: &OutputCamera<T>,
        size: ImageSize,
        table: &mut [u32],
    ) -> Result<MeshGrid, Error> {
        let grid = MeshGrid::new(size, DW100_STEP_LOG2)?;
        ensure_capacity(grid.table_len(MeshFormat::Dw100), table.len())?;
        let row_len = grid.row_len(MeshFormat::Dw100);
        let q4 = |p: T| quantize(p * T::from_u32(16), 0.0, 65535.0) as u32;
        self.for_each_vertex(output, grid, |c, r, u, v| {
            table[r * row_len + c] = q4(u) | (q4(v) << 16);
        })?;
        Ok(grid)
    }

    /// How far a mesh, decoded and interpolated as the hardware does, strays from the exact
    /// undistortion map over every pixel of the `size` output.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a bad size or output camera, or a mesh whose grid does
    /// not fit `size`; [`Error::BufferTooSmall`] for a short table.
    pub fn mesh_error(
        &self,
        output: &OutputCamera<T>,
        size: ImageSize,
        mesh: &Mesh<'_>,
    ) -> Result<MeshAccuracy<T>, Error> {
        mesh.validate()?;
        let grid = mesh.grid();
        if grid != MeshGrid::new(size, grid.step_log2)? {
            return Err(Error::invalid(
                "mesh",
                "its grid does not match the image size",
            ));
        }
        let ray = output.pixel_to_ray()?;
        // The positions remap_mesh samples at, segment by segment, against the exact map.
        let (mut max_px, mut sum) = (T::ZERO, T::ZERO);
        let width = size.width() as usize;
        let (mut xs, mut ys) = ([0f32; SEGMENT], [0f32; SEGMENT]);
        let mut vertices = SegmentVertices::new();
        for v in 0..size.height() as usize {
            for u0 in (0..width).step_by(SEGMENT) {
                let len = SEGMENT.min(width - u0);
                vertices.row_sources(mesh, v, u0, &mut xs[..len], &mut ys[..len]);
                for (k, (&mu, &mv)) in xs[..len].iter().zip(&ys[..len]).enumerate() {
                    let (eu, ev) = self.source_of(&ray, T::from_usize(u0 + k), T::from_usize(v));
                    let (du, dv) = (T::from_f32(mu) - eu, T::from_f32(mv) - ev);
                    let err = (du * du + dv * dv).sqrt();
                    max_px = if err > max_px { err } else { max_px };
                    sum += err;
                }
            }
        }
        Ok(MeshAccuracy {
            max_px,
            mean_px: sum / T::from_usize(size.pixel_count()),
        })
    }
}

/// How far an interpolated mesh strays from the exact map, in the camera's precision (a
/// measurement, not an error type).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshAccuracy<T: Real = f64> {
    /// Largest distance over all output pixels, pixels.
    pub max_px: T,
    /// Mean distance, pixels.
    pub mean_px: T,
}

/// The old name of [`MeshAccuracy`].
#[deprecated(note = "renamed MeshAccuracy: it is a measurement, not an error type")]
pub type MeshError<T = f64> = MeshAccuracy<T>;

/// `v` rounded to the nearest integer (ties to even) and clamped to `[lo, hi]`, in `T`.
#[inline(always)]
fn quantize<T: Real>(v: T, lo: f32, hi: f32) -> f32 {
    let r = v.round_ties_even();
    let (lo, hi) = (T::from_f32(lo), T::from_f32(hi));
    let clamped = if r < lo {
        lo
    } else if r > hi {
        hi
    } else {
        r
    };
    clamped.to_f32()
}

/// Remaps `src` into `dst` straight from a mesh table, interpolating the mesh bilinearly per
/// output pixel as an LDC block does, with no dense map in memory. The mesh's grid must
/// match `dst`'s size.
///
/// # Errors
/// As [`crate::remap::remap`], and [`Error::InvalidArgument`] for a mesh that does not fit `dst`.
pub fn remap_mesh<S: Sample>(
    src: &ImageRef<'_, S>,
    mesh: &Mesh<'_>,
    dst: &mut ImageMut<'_, S>,
    interpolation: Interpolation,
    border: Border<S>,
) -> Result<(), Error> {
    let band = mesh_band(mesh, dst)?;
    remap_mesh_rows(src, mesh, 0, dst, interpolation, border, band)
}

/// [`remap_mesh`] on `threads` threads (0: one per available core; feature `std`), in bands
/// of whole mesh blocks: bit for bit the same result.
///
/// # Errors
/// As [`remap_mesh`].
#[cfg(feature = "std")]
pub fn remap_mesh_parallel<S: Sample + Send + Sync>(
    src: &ImageRef<'_, S>,
    mesh: &Mesh<'_>,
    dst: &mut ImageMut<'_, S>,
    interpolation: Interpolation,
    border: Border<S>,
    threads: usize,
) -> Result<(), Error> {
    let band = mesh_band(mesh, dst)?;
    crate::remap::in_bands(dst, threads, band, |first, rows| {
        remap_mesh_rows(src, mesh, first, rows, interpolation, border, band)
    })
}

/// Checks that `mesh` fits `dst`; the rows of one block of it.
fn mesh_band<S>(mesh: &Mesh<'_>, dst: &ImageMut<'_, S>) -> Result<usize, Error> {
    mesh.validate()?;
    let grid = mesh.grid();
    let size = ImageSize::new(dst.width, dst.height)?;
    if grid != MeshGrid::new(size, grid.step_log2)? {
        return Err(Error::invalid(
            "mesh",
            "its grid does not match the destination size",
        ));
    }
    Ok(1usize << grid.step_log2)
}

/// Remaps `dst`, the destination's rows from `first` on, from `mesh`.
fn remap_mesh_rows<S: Sample>(
    src: &ImageRef<'_, S>,
    mesh: &Mesh<'_>,
    first: usize,
    dst: &mut ImageMut<'_, S>,
    interpolation: Interpolation,
    border: Border<S>,
    band: usize,
) -> Result<(), Error> {
    let positions = MeshRows {
        mesh,
        first,
        vertices: SegmentVertices::new(),
    };
    remap_with(src, dst, interpolation, border, band, positions)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::remap::SEGMENT;

    /// The position of output pixel `(u, v)` by bilinear interpolation of the vertices, in
    /// f64: what `row_sources` computes incrementally.
    fn interpolated(mesh: &Mesh<'_>, u: usize, v: usize) -> (f64, f64) {
        let step = 1usize << mesh.grid().step_log2;
        let (col, row) = (u / step, v / step);
        let (fu, fv) = (
            (u % step) as f64 / step as f64,
            (v % step) as f64 / step as f64,
        );
        let at = |c, r| {
            let (x, y) = mesh.vertex(c, r);
            (f64::from(x), f64::from(y))
        };
        let lerp =
            |a: (f64, f64), b: (f64, f64), t: f64| (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        let top = lerp(at(col, row), at(col + 1, row), fu);
        let bottom = lerp(at(col, row + 1), at(col + 1, row + 1), fu);
        lerp(top, bottom, fv)
    }

    #[cfg(feature = "std")]
    #[test]
    fn mesh_bands_give_the_single_thread_result_to_the_bit() {
        use crate::remap::{Border, ImageMut, ImageRef, Interpolation};
        let size = ImageSize::new(301, 123).unwrap();
        let camera = Camera::from_hfov(80.0, size, 150.0, 61.0)
            .unwrap()
            .with_distortion(crate::Distortion {
                k1: -0.15,
                k2: 0.03,
                ..crate::Distortion::NONE
            })
            .unwrap();
        let output = OutputCamera::same_as(&camera);
        let (w, h) = (size.width() as usize, size.height() as usize);
        let src_data: Vec<u8> = (0..w * h).map(|i| ((i * 31) ^ (i / 5)) as u8).collect();
        let src = ImageRef {
            data: &src_data,
            width: size.width(),
            height: size.height(),
            stride: w,
            channels: 1,
        };
        for step_log2 in [3, 4, 5] {
            let grid = MeshGrid::new(size, step_log2).unwrap();
            let mut table = vec![0i16; grid.table_len(MeshFormat::TiLdc)];
            camera
                .mesh_ti_ldc(&output, size, step_log2, &mut table)
                .unwrap();
            let mesh = Mesh::TiLdc(grid, &table);
            let run = |threads: Option<usize>| {
                let mut out = vec![0u8; w * h];
                let mut dst = ImageMut {
                    data: &mut out,
                    width: size.width(),
                    height: size.height(),
                    stride: w,
                    channels: 1,
                };
                let (i, b) = (Interpolation::Bilinear, Border::Constant(0));
                match threads {
                    None => remap_mesh(&src, &mesh, &mut dst, i, b),
                    Some(t) => remap_mesh_parallel(&src, &mesh, &mut dst, i, b, t),
                }
                .unwrap();
                out
            };
            let one = run(None);
            for threads in [0, 1, 2, 3, 7, 100] {
                assert!(
                    run(Some(threads)) == one,
                    "step 2^{step_log2}, {threads} threads"
                );
            }
        }
    }

    /// `remap_mesh` (which blends eight pixels at a time from the mesh rows' lines where
    /// it can) gives the bytes of `remap` through a dense map of the positions that
    /// `row_sources` computes, inside the image and across its border.
    #[cfg(feature = "std")]
    #[test]
    fn mesh_lines_blend_as_the_positions_they_stand_for() {
        use crate::remap::{remap, Border, ImageMut, ImageRef, Interpolation};
        let size = ImageSize::new(333, 97).unwrap();
        let (w, h) = (size.width() as usize, size.height() as usize);
        for (k1, channels, step_log2) in [
            (-0.2, 1, 3),
            (-0.2, 3, 4),
            (0.12, 4, 3),
            (0.12, 1, 5),
            (-0.2, 3, 2),
        ] {
            let camera = Camera::from_hfov(75.0, size, 166.0, 48.0)
                .unwrap()
                .with_distortion(crate::Distortion {
                    k1,
                    p1: 0.002,
                    ..crate::Distortion::NONE
                })
                .unwrap();
            let grid = MeshGrid::new(size, step_log2).unwrap();
            let mut table = vec![0i16; grid.table_len(MeshFormat::TiLdc)];
            let output = OutputCamera::same_as(&camera);
            camera
                .mesh_ti_ldc(&output, size, step_log2, &mut table)
                .unwrap();
            let mesh = Mesh::TiLdc(grid, &table);
            let (mut map_x, mut map_y) = (vec![0f32; w * h], vec![0f32; w * h]);
            let mut vertices = SegmentVertices::new();
            for v in 0..h {
                for u0 in (0..w).step_by(SEGMENT) {
                    let range = v * w + u0..v * w + (u0 + SEGMENT).min(w);
                    let (xs, ys) = (&mut map_x[range.clone()], &mut map_y[range]);
                    vertices.row_sources(&mesh, v, u0, xs, ys);
                }
            }
            let outside = map_x
                .iter()
                .zip(&map_y)
                .filter(|&(&x, &y)| {
                    !(x >= 0.0 && y >= 0.0 && x < (w - 1) as f32 && y < (h - 1) as f32)
                })
                .count();
            assert_eq!(outside > 0, k1 > 0.0, "k1 {k1}: {outside} outside");
            let c = channels as usize;
            let src_data: Vec<u8> = (0..w * h * c).map(|i| ((i * 37) ^ (i / 7)) as u8).collect();
            let src = ImageRef {
                data: &src_data,
                width: size.width(),
                height: size.height(),
                stride: w * c,
                channels,
            };
            let run = |by_mesh: bool| {
                let mut out = vec![0u8; w * h * c];
                let mut dst = ImageMut {
                    data: &mut out,
                    width: size.width(),
                    height: size.height(),
                    stride: w * c,
                    channels,
                };
                let (i, b) = (Interpolation::Bilinear, Border::Constant(7));
                if by_mesh {
                    remap_mesh(&src, &mesh, &mut dst, i, b).unwrap();
                } else {
                    remap(&src, &map_x, &map_y, &mut dst, i, b).unwrap();
                }
                out
            };
            assert!(
                run(true) == run(false),
                "k1 {k1}, {channels} channels, step 2^{step_log2}"
            );
        }
    }

    #[test]
    fn row_sources_interpolate_the_vertices_for_every_step() {
        // A width that leaves a short last segment, and blocks that end inside it.
        let size = ImageSize::new(2 * SEGMENT as u32 + 77, 40).unwrap();
        for m in 0..=MAX_STEP_LOG2 {
            let grid = MeshGrid::new(size, m).unwrap();
            let mut table = vec![0f32; grid.table_len(MeshFormat::F32)];
            let mut state = u64::from(m) + 1;
            for value in &mut table {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1);
                *value = (state >> 40) as f32 / (1u64 << 24) as f32 * 500.0;
            }
            let mesh = Mesh::F32(grid, &table);
            let mut vertices = SegmentVertices::new();
            let (mut xs, mut ys) = ([0f32; SEGMENT], [0f32; SEGMENT]);
            for v in [0usize, 1, 17, 39] {
                for u0 in (0..size.width() as usize).step_by(SEGMENT) {
                    let len = SEGMENT.min(size.width() as usize - u0);
                    vertices.row_sources(&mesh, v, u0, &mut xs[..len], &mut ys[..len]);
                    for j in 0..len {
                        let (x, y) = interpolated(&mesh, u0 + j, v);
                        let err = (f64::from(xs[j]) - x)
                            .abs()
                            .max((f64::from(ys[j]) - y).abs());
                        assert!(err < 1e-3, "m {m}, pixel ({}, {v}): off by {err}", u0 + j);
                    }
                }
            }
        }
    }
}
