//! Channel-planar feature maps with an optional zero border, and the packed
//! 3x3 weights the kernels read.
#![allow(unsafe_code)]

/// Output channels a kernel tile computes at once.
pub(crate) const BLOCK: usize = 6;
/// Packed weights per tap and block: [`BLOCK`] values padded to two
/// 4-lane vectors, so NEON loads them whole.
pub(crate) const BLOCK_STRIDE: usize = 8;
/// Taps of a 3x3 kernel.
pub(crate) const TAPS: usize = 9;
/// Rows of the convolution output that one kernel tile covers.
pub(crate) const PAIR: usize = 2;
/// Width of the zero border around a padded map (the 3x3 kernels' reach).
pub(crate) const BORDER: usize = 1;
/// Row lengths of padded maps are rounded up to this many floats.
const ROW_ALIGN: usize = 16;

/// Where element `(c, y, x)` of a `channels x height x width` map lives in
/// its buffer: `origin + c * plane + (y - row_shift) * stride + x`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Layout {
    /// Channels.
    pub channels: usize,
    /// Rows of the map (border excluded).
    pub height: usize,
    /// Columns of the map (border excluded).
    pub width: usize,
    /// Floats from one row to the next.
    pub stride: usize,
    /// Floats from one channel to the next.
    pub plane: usize,
    /// Index of element `(0, 0, 0)`.
    pub origin: usize,
    /// Map row held in buffer row 0: a band of a taller map.
    pub row_shift: isize,
}

impl Layout {
    /// A map with a [`BORDER`]-wide zero border all round, as a 3x3
    /// convolution with padding 1 reads it.
    pub fn padded(channels: usize, height: usize, width: usize) -> Self {
        let stride = (width + 2 * BORDER).next_multiple_of(ROW_ALIGN);
        Self {
            channels,
            height,
            width,
            stride,
            plane: stride * (height + 2 * BORDER),
            origin: BORDER * stride + BORDER,
            row_shift: 0,
        }
    }

    /// A dense `channels x height x width` map (the layout of a tensor).
    pub fn dense(channels: usize, height: usize, width: usize) -> Self {
        Self {
            channels,
            height,
            width,
            stride: width,
            plane: width * height,
            origin: 0,
            row_shift: 0,
        }
    }

    /// This layout holding rows `first..` of a taller map.
    pub fn with_first_row(mut self, first: isize) -> Self {
        self.row_shift = first;
        self
    }

    /// Floats the buffer needs.
    pub fn len(&self) -> usize {
        self.channels * self.plane
    }

    /// Index of element `(c, y, x)`; `y` and `x` may reach into the border.
    #[inline]
    pub fn index(&self, c: usize, y: isize, x: isize) -> usize {
        let offset = (y - self.row_shift) * self.stride as isize + x;
        (self.origin + c * self.plane).wrapping_add_signed(offset)
    }
}

/// The weights and biases of one 3x3 convolution (stride 1, padding 1),
/// packed by blocks of [`BLOCK`] output channels as
/// `[block][input channel][tap][BLOCK_STRIDE]`. The last block is padded
/// with zero weights when the output count is not a multiple of [`BLOCK`];
/// the kernels compute its padding lanes and do not store them.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PackedConv {
    /// Input channels.
    pub inputs: usize,
    /// Output channels.
    pub outputs: usize,
    /// Packed weights.
    pub weights: Vec<f32>,
    /// One bias per output channel.
    pub bias: Vec<f32>,
}

impl PackedConv {
    /// Packs ONNX-ordered weights (`outputs x inputs x 3 x 3`). `None` when
    /// the lengths disagree or a count is zero.
    pub fn new(inputs: usize, outputs: usize, weights: &[f32], bias: &[f32]) -> Option<Self> {
        if inputs == 0
            || outputs == 0
            || weights.len() != outputs * inputs * TAPS
            || bias.len() != outputs
        {
            return None;
        }
        let blocks = outputs.div_ceil(BLOCK);
        let mut packed = vec![0.0; blocks * inputs * TAPS * BLOCK_STRIDE];
        for (o, kernel) in weights.chunks_exact(inputs * TAPS).enumerate() {
            let (block, lane) = (o / BLOCK, o % BLOCK);
            for (k, &w) in kernel.iter().enumerate() {
                packed[(block * inputs * TAPS + k) * BLOCK_STRIDE + lane] = w;
            }
        }
        Some(Self {
            inputs,
            outputs,
            weights: packed,
            bias: bias.to_vec(),
        })
    }

    /// Blocks of [`BLOCK`] output channels, the last one maybe partial.
    #[inline]
    pub fn blocks(&self) -> usize {
        self.outputs.div_ceil(BLOCK)
    }

    /// The packed weights of output block `block`.
    #[inline]
    pub fn block(&self, block: usize) -> &[f32] {
        let len = self.inputs * TAPS * BLOCK_STRIDE;
        &self.weights[block * len..(block + 1) * len]
    }

    /// The weights in ONNX order (`outputs x inputs x 3 x 3`), then the
    /// biases: what [`PackedConv::new`] takes.
    pub fn onnx_values(&self) -> impl Iterator<Item = f32> + '_ {
        let taps = (0..self.outputs).flat_map(move |o| {
            (0..self.inputs)
                .flat_map(move |i| (0..TAPS).map(move |k| self.weight(o, i, k / 3, k % 3)))
        });
        taps.chain(self.bias.iter().copied())
    }

    /// Weight of output `o`, input `i`, tap `(ky, kx)`.
    #[inline]
    pub fn weight(&self, o: usize, i: usize, ky: usize, kx: usize) -> f32 {
        let k = i * TAPS + ky * 3 + kx;
        self.block(o / BLOCK)[k * BLOCK_STRIDE + o % BLOCK]
    }
}

/// One convolution layer over raw buffers: what every kernel call of the
/// layer shares.
#[derive(Clone, Copy)]
pub(crate) struct Pass<'a> {
    /// Input map, laid out as `sl`, with its zero border.
    pub src: *const f32,
    /// Layout of `src`.
    pub sl: &'a Layout,
    /// The convolution.
    pub conv: &'a PackedConv,
    /// Output map, laid out as `dl`. Output channel `o` goes to channel
    /// `o` of `dl`: to write into later channels of a map (a
    /// concatenation), point `dst` that many planes further.
    pub dst: *mut f32,
    /// Layout of `dst`.
    pub dl: &'a Layout,
    /// The activation.
    pub act: Activation,
    /// Max-pool 2x2 after the activation.
    pub pool: bool,
}

/// The activation after a convolution's bias: `max(v, slope v)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Activation {
    /// Slope below zero, in `[0, 1]`: 0 is a ReLU, 0.1 LiftFeat's LeakyReLU.
    pub slope: f32,
}

impl Activation {
    /// `max(v, 0)`.
    pub const RELU: Self = Self { slope: 0.0 };

    /// `max(v, 1 v) = v`: a convolution with no activation after it.
    pub const IDENTITY: Self = Self { slope: 1.0 };

    /// A LeakyReLU; `None` outside `[0, 1]`, where `max(v, slope v)` is not one.
    pub fn leaky(slope: f32) -> Option<Self> {
        (0.0..=1.0).contains(&slope).then_some(Self { slope })
    }

    /// The activation of `v`.
    #[inline]
    pub fn apply(self, v: f32) -> f32 {
        v.max(self.slope * v)
    }
}

impl Pass<'_> {
    /// Calls `f(at, w)` for every input channel and tap of the tile whose
    /// top-left output is `(2 pair, x0)` in output block `block`: `at`
    /// points at the input under the tap for that output, `w` at the tap's
    /// [`BLOCK_STRIDE`] packed weights. The kernels' shared walk.
    ///
    /// # Safety
    /// `self.src` holds `self.sl` with its zero border, and the tile lies
    /// inside the map.
    #[inline(always)]
    pub unsafe fn for_each_tap(
        &self,
        block: usize,
        pair: usize,
        x0: usize,
        mut f: impl FnMut(*const f32, *const f32),
    ) {
        let stride = self.sl.stride;
        let y0 = (pair * PAIR) as isize;
        let w = self.conv.block(block).as_ptr();
        for i in 0..self.conv.inputs {
            let base = self.src.add(self.sl.index(i, y0 - 1, x0 as isize - 1));
            let wi = w.add(i * TAPS * BLOCK_STRIDE);
            for ky in 0..3 {
                for kx in 0..3 {
                    f(
                        base.add(ky * stride + kx),
                        wi.add((ky * 3 + kx) * BLOCK_STRIDE),
                    );
                }
            }
        }
    }
}

// SAFETY: the threads of one layer read `src` and write disjoint rows of
// `dst`; the buffers outlive the scoped threads.
unsafe impl Send for Pass<'_> {}
unsafe impl Sync for Pass<'_> {}
