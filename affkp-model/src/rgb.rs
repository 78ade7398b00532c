//! The RGB branch: a dilated ResNet (output stride 8) with a pyramid pooling
//! module and upsampling stages, as PSPNet in PVN3D (`pvn3d/lib/pspnet.py`,
//! `extractors.py`). Field names follow torchvision's ResNet (`conv1`,
//! `bn1`, `layer1.0.conv1`, `downsample`...) so ImageNet weights map onto
//! them by name.

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{
    BatchNorm, BatchNormConfig, Dropout, DropoutConfig, PRelu, PReluConfig, PaddingConfig2d,
};
use burn::tensor::module::{adaptive_avg_pool2d, conv2d, interpolate};
use burn::tensor::ops::{ConvOptions, InterpolateMode, InterpolateOptions};
use burn::tensor::{Device, Tensor, activation::relu};

use crate::config::FakpConfig;

/// A 1x1 convolution and batch norm that match a residual's shape
/// (torchvision's `downsample.0` / `downsample.1`).
#[derive(Module, Debug)]
pub struct Downsample {
    /// 1x1 convolution (torchvision `downsample.0`).
    pub conv: Conv2d,
    /// Batch norm (torchvision `downsample.1`).
    pub bn: BatchNorm,
}

/// ResNet's BasicBlock: two 3x3 convolutions with batch norm and a residual.
#[derive(Module, Debug)]
pub struct BasicBlock {
    /// First 3x3 convolution (carries the stride).
    pub conv1: Conv2d,
    /// Its batch norm.
    pub bn1: BatchNorm,
    /// Second 3x3 convolution.
    pub conv2: Conv2d,
    /// Its batch norm.
    pub bn2: BatchNorm,
    /// Shape-matching residual path, where the shape changes.
    pub downsample: Option<Downsample>,
}

fn conv(
    c_in: usize,
    c_out: usize,
    k: usize,
    stride: usize,
    dilation: usize,
    device: &Device,
) -> Conv2d {
    let pad = dilation * (k / 2);
    Conv2dConfig::new([c_in, c_out], [k, k])
        .with_stride([stride, stride])
        .with_dilation([dilation, dilation])
        .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
        .with_bias(false)
        .init(device)
}

impl BasicBlock {
    fn new(c_in: usize, c_out: usize, stride: usize, dilation: usize, device: &Device) -> Self {
        let downsample = (stride != 1 || c_in != c_out).then(|| Downsample {
            conv: conv(c_in, c_out, 1, stride, 1, device),
            bn: BatchNormConfig::new(c_out).init(device),
        });
        BasicBlock {
            conv1: conv(c_in, c_out, 3, stride, dilation, device),
            bn1: BatchNormConfig::new(c_out).init(device),
            conv2: conv(c_out, c_out, 3, 1, dilation, device),
            bn2: BatchNormConfig::new(c_out).init(device),
            downsample,
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let identity = match &self.downsample {
            Some(d) => d.bn.forward(d.conv.forward(x.clone())),
            None => x.clone(),
        };
        let y = relu(self.bn1.forward(self.conv1.forward(x)));
        let y = self.bn2.forward(self.conv2.forward(y));
        relu(y + identity)
    }
}

/// A ResNet of BasicBlocks dilated to output stride 8 (torchvision names).
#[derive(Module, Debug)]
pub struct ResNet {
    /// 7x7 stem convolution, stride 2.
    pub conv1: Conv2d,
    /// Stem batch norm.
    pub bn1: BatchNorm,
    /// 3x3 max pool, stride 2.
    pub maxpool: MaxPool2d,
    /// Layer 1 (stride 1).
    pub layer1: Vec<BasicBlock>,
    /// Layer 2 (stride 2).
    pub layer2: Vec<BasicBlock>,
    /// Layer 3 (stride 1, dilation 2).
    pub layer3: Vec<BasicBlock>,
    /// Layer 4 (stride 1, dilation 4).
    pub layer4: Vec<BasicBlock>,
}

impl ResNet {
    fn new(c: &FakpConfig, device: &Device) -> Self {
        let w = &c.resnet_widths;
        let b = &c.resnet_blocks;
        let layer = |c_in: usize, c_out: usize, n: usize, stride: usize, dilation: usize| {
            (0..n)
                .map(|i| {
                    if i == 0 {
                        // The first block of a dilated layer keeps the
                        // previous dilation, as torchvision does.
                        BasicBlock::new(c_in, c_out, stride, (dilation / 2).max(1), device)
                    } else {
                        BasicBlock::new(c_out, c_out, 1, dilation, device)
                    }
                })
                .collect::<Vec<_>>()
        };
        ResNet {
            conv1: Conv2dConfig::new([3, c.resnet_stem], [7, 7])
                .with_stride([2, 2])
                .with_padding(PaddingConfig2d::Explicit(3, 3, 3, 3))
                .with_bias(false)
                .init(device),
            bn1: BatchNormConfig::new(c.resnet_stem).init(device),
            maxpool: MaxPool2dConfig::new([3, 3])
                .with_strides([2, 2])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .init(),
            layer1: layer(c.resnet_stem, w[0], b[0], 1, 1),
            layer2: layer(w[0], w[1], b[1], 2, 1),
            layer3: layer(w[1], w[2], b[2], 1, 2),
            layer4: layer(w[2], w[3], b[3], 1, 4),
        }
    }

    /// The stride-8 output and, where `keep` asks, the stem's map after
    /// its ReLU (stride 2) and layer 1's output (stride 4).
    fn forward_keep(&self, x: Tensor<4>, keep: bool) -> ResNetMaps {
        let stem = relu(self.bn1.forward(stem_conv(&self.conv1, x)));
        let mut x = self.maxpool.forward(stem.clone());
        for blk in &self.layer1 {
            x = blk.forward(x);
        }
        let layer1 = keep.then(|| x.clone());
        for blk in self.layer2.iter().chain(&self.layer3).chain(&self.layer4) {
            x = blk.forward(x);
        }
        ResNetMaps {
            out: x,
            stem: keep.then_some(stem),
            layer1,
        }
    }
}

/// What [`ResNet::forward_keep`] returns.
struct ResNetMaps {
    /// The stride-8 output.
    out: Tensor<4>,
    /// The stem's map after its ReLU, stride 2 (when kept).
    stem: Option<Tensor<4>>,
    /// Layer 1's output, stride 4 (when kept).
    layer1: Option<Tensor<4>>,
}

/// Input channels a convolution is given at least, zero channels added:
/// burn-flex (0.22) runs a convolution of at most 4 input channels and at
/// most 16 outputs (the `small` stem, 3 -> 16) on a direct loop that is
/// 2-2.5 times slower on a 320 x 240 image than its im2col + GEMM path
/// (15.8 ms against 6.5 ms with 5 channels, 2 cores).
const STEM_MIN_CHANNELS: usize = 5;

/// `conv.forward(x)` with zero input channels (and zero weights for them)
/// added up to [`STEM_MIN_CHANNELS`]: the same sums (the added terms are
/// all `0 * 0`), on the faster path. Differentiable in the weight as the
/// plain call is.
fn stem_conv(conv: &Conv2d, x: Tensor<4>) -> Tensor<4> {
    let [b, c_in, h, w] = x.dims();
    let explicit = match conv.padding {
        PaddingConfig2d::Explicit(top, left, bottom, right) => Some([(top, bottom), (left, right)]),
        _ => None,
    };
    let Some(padding) = explicit.filter(|_| c_in < STEM_MIN_CHANNELS && conv.groups == 1) else {
        return conv.forward(x);
    };
    let extra = STEM_MIN_CHANNELS - c_in;
    let device = x.device();
    let x = Tensor::cat(vec![x, Tensor::zeros([b, extra, h, w], &device)], 1);
    let weight = conv.weight.val();
    let [c_out, _, kh, kw] = weight.dims();
    let weight = Tensor::cat(
        vec![weight, Tensor::zeros([c_out, extra, kh, kw], &device)],
        1,
    );
    let options = ConvOptions::new_with_padding(conv.stride, padding, conv.dilation, 1);
    conv2d(x, weight, conv.bias.as_ref().map(|p| p.val()), options)
}

/// One pyramid-pooling stage: adaptive average pool to `bin x bin`, 1x1 conv.
#[derive(Module, Debug)]
pub struct PspStage {
    /// The 1x1 convolution.
    pub conv: Conv2d,
    /// The bin count per side.
    pub bin: usize,
}

/// One upsampling stage: bilinear x2, 3x3 convolution, batch norm, PReLU.
#[derive(Module, Debug)]
pub struct UpStage {
    /// The 3x3 convolution.
    pub conv: Conv2d,
    /// Its batch norm.
    pub bn: BatchNorm,
    /// PReLU activation.
    pub act: PRelu,
}

/// The RGB branch: ResNet, PSP, upsampling stages and the final 1x1 conv.
#[derive(Module, Debug)]
pub struct RgbBranch {
    /// The dilated ResNet.
    pub resnet: ResNet,
    /// Pyramid pooling stages.
    pub psp: Vec<PspStage>,
    /// The 1x1 bottleneck after the pyramid concat.
    pub bottleneck: Conv2d,
    /// Dropout after the bottleneck.
    pub dropout: Dropout,
    /// Upsampling stages.
    pub up: Vec<UpStage>,
    /// Final 1x1 conv to the per-pixel feature.
    pub head: Conv2d,
}

impl RgbBranch {
    /// Builds the branch for `c` (sizes already validated).
    pub fn new(c: &FakpConfig, device: &Device) -> Self {
        let c4 = c.resnet_widths[3];
        let psp = c
            .psp_bins
            .iter()
            .map(|&bin| PspStage {
                conv: Conv2dConfig::new([c4, c4], [1, 1])
                    .with_bias(false)
                    .init(device),
                bin,
            })
            .collect::<Vec<_>>();
        let mut c_in = c.psp_out;
        let up = c
            .up_channels
            .iter()
            .enumerate()
            .map(|(k, &c_out)| {
                let s = UpStage {
                    conv: Conv2dConfig::new([c_in + c.up_skip_channels(k), c_out], [3, 3])
                        .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                        .init(device),
                    bn: BatchNormConfig::new(c_out).init(device),
                    act: PReluConfig::new().init(device),
                };
                c_in = c_out;
                s
            })
            .collect();
        RgbBranch {
            resnet: ResNet::new(c, device),
            bottleneck: Conv2dConfig::new([c4 * (psp.len() + 1), c.psp_out], [1, 1]).init(device),
            psp,
            dropout: DropoutConfig::new(c.psp_dropout).init(),
            up,
            head: Conv2dConfig::new([c_in, c.rgb_features], [1, 1]).init(device),
        }
    }

    /// The per-pixel feature map `[B, rgb_features, h, w]` of images
    /// `[B, 3, H, W]`, with `h = H / 8 * 2^stages`. Each upsampling stage
    /// is given the skip feature of its output stride where the stage's
    /// convolution has inputs for it ([`FakpConfig::up_skips`]).
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let skips = self
            .up
            .first()
            .is_some_and(|s| s.conv.weight.dims()[1] > self.bottleneck.weight.dims()[0]);
        let image = skips.then(|| x.clone());
        let maps = self.resnet.forward_keep(x, skips);
        let f = maps.out;
        let [_, _, h, w] = f.dims();
        let mut parts = vec![f.clone()];
        for s in &self.psp {
            let p = s
                .conv
                .forward(adaptive_avg_pool2d(f.clone(), [s.bin, s.bin]));
            parts.push(interpolate(
                p,
                InterpolateOptions::new(InterpolateMode::Bilinear)
                    .with_align_corners(true)
                    .with_output_size([h, w]),
            ));
        }
        let mut x = self
            .dropout
            .forward(relu(self.bottleneck.forward(Tensor::cat(parts, 1))));
        let mut sources = [maps.layer1, maps.stem, image].into_iter();
        for s in &self.up {
            let [_, _, h, w] = x.dims();
            x = interpolate(
                x,
                InterpolateOptions::new(InterpolateMode::Bilinear)
                    .with_align_corners(true)
                    .with_output_size([2 * h, 2 * w]),
            );
            if let Some(skip) = sources.next().flatten() {
                let [_, _, sh, sw] = skip.dims();
                // A side not divisible by 8 rounds the strides up: the
                // skip is resampled onto the upsampled grid.
                let skip = if (sh, sw) == (2 * h, 2 * w) {
                    skip
                } else {
                    interpolate(
                        skip,
                        InterpolateOptions::new(InterpolateMode::Bilinear)
                            .with_align_corners(true)
                            .with_output_size([2 * h, 2 * w]),
                    )
                };
                x = Tensor::cat(vec![x, skip], 1);
            }
            x = s.act.forward(s.bn.forward(s.conv.forward(x)));
        }
        self.head.forward(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    fn values(t: Tensor<4>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    fn assert_close(a: &[f32], b: &[f32]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-4 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }

    #[test]
    fn the_padded_stem_gives_the_plain_convolution_and_its_gradient() {
        // The small stem (3 -> 16, 7x7, stride 2, padding 3) on an odd-sized
        // image, and a 4-channel conv with a bias and a dilation.
        let device = Device::flex().autodiff();
        for (c_in, c_out, k, stride, dilation, bias) in
            [(3, 16, 7, 2, 1, false), (4, 8, 3, 1, 2, true)]
        {
            let pad = dilation * (k / 2);
            let conv = Conv2dConfig::new([c_in, c_out], [k, k])
                .with_stride([stride, stride])
                .with_dilation([dilation, dilation])
                .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
                .with_bias(bias)
                .init(&device);
            let x = Tensor::<4>::random([2, c_in, 23, 30], Distribution::Normal(0.0, 1.0), &device);
            let fast = stem_conv(&conv, x.clone());
            let plain = conv.forward(x);
            assert_eq!(fast.dims(), plain.dims());
            let g_fast = fast.clone().powf_scalar(2.0).sum().backward();
            let g_plain = plain.clone().powf_scalar(2.0).sum().backward();
            assert_close(&values(fast.inner()), &values(plain.inner()));
            let w_fast = conv.weight.grad(&g_fast).unwrap();
            let w_plain = conv.weight.grad(&g_plain).unwrap();
            assert_close(&values(w_fast), &values(w_plain));
        }
        // Enough channels already, or padding that is not explicit: the
        // plain call itself.
        let conv = Conv2dConfig::new([6, 4], [3, 3]).init(&Device::flex());
        let x = Tensor::<4>::random([1, 6, 9, 9], Distribution::Default, &Device::flex());
        assert_eq!(values(stem_conv(&conv, x.clone())), values(conv.forward(x)));
    }
}
