//! Model folders (a config JSON and the weights), [`FakpModel`] for
//! inference, and ImageNet initialisation of the ResNet from SafeTensors.
//!
//! A model folder holds:
//!
//! ```text
//! DIR/config.json   the FakpConfig (JSON; "version" first of all)
//! DIR/model.bpk     the weights (burn's burnpack format)
//! ```

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::store::{BurnpackStore, ModuleSnapshot, PyTorchToBurnAdapter, SafetensorsStore};
use burn::tensor::{Device, Tensor, TensorData};

use crate::config::{FORMAT_VERSION, FakpConfig, SideDecoding};
use crate::error::{ModelError, Result};
use crate::fakp::{Batch, FakpNet, to_prediction};
use crate::input::{NetworkInput, Prediction};
use crate::network::AffordanceNetwork;
use crate::sides::name_pairs;

/// The config file of a model folder.
pub const CONFIG_FILE: &str = "config.json";
/// The weights file of a model folder.
pub const WEIGHTS_FILE: &str = "model.bpk";

/// The device inference and training run on: the Flex CPU backend (rayon
/// threads, SIMD), or the first GPU through wgpu when the `wgpu` feature is
/// on and `AFFKP_DEVICE=wgpu` is set.
pub fn default_device() -> Device {
    #[cfg(feature = "wgpu")]
    if std::env::var("AFFKP_DEVICE").is_ok_and(|v| v == "wgpu") {
        return Device::wgpu(Default::default());
    }
    Device::flex()
}

/// Writes `bytes` to `path` through a temporary file in the same folder and
/// a rename, so a reader never sees a half-written file.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_path(path);
    std::fs::write(&tmp, bytes).map_err(|e| ModelError::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| ModelError::io(path, e))
}

/// A sibling temporary path of `path` (same folder, so rename is atomic).
pub(crate) fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

/// Reads and checks a config JSON: the version is read first, so a config
/// of another version is named as such even when its fields differ.
///
/// # Errors
/// [`ModelError::Io`], [`ModelError::Json`], [`ModelError::Version`],
/// [`ModelError::InvalidConfig`].
pub fn read_config(path: &Path) -> Result<FakpConfig> {
    let text = std::fs::read_to_string(path).map_err(|e| ModelError::io(path, e))?;
    parse_config(&text, path)
}

/// Parses a config from JSON text (`path` names it in errors).
///
/// # Errors
/// As [`read_config`].
pub fn parse_config(text: &str, path: &Path) -> Result<FakpConfig> {
    let json = |reason: String| ModelError::Json {
        path: path.to_owned(),
        reason,
    };
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| json(e.to_string()))?;
    match value.get("version").and_then(serde_json::Value::as_u64) {
        Some(v) if v == u64::from(FORMAT_VERSION) => {}
        Some(v) => {
            return Err(ModelError::Version {
                found: u32::try_from(v).unwrap_or(u32::MAX),
                expected: FORMAT_VERSION,
            });
        }
        None => {
            return Err(json(
                "no \"version\" number: not an affkp model config".into(),
            ));
        }
    }
    let config: FakpConfig = serde_json::from_value(value).map_err(|e| json(e.to_string()))?;
    config.validate()?;
    Ok(config)
}

/// Writes a model folder: `config.json` and `model.bpk` (both atomically).
///
/// # Errors
/// [`ModelError::Io`] / [`ModelError::Weights`] naming the file.
pub fn save_model(dir: &Path, config: &FakpConfig, net: &FakpNet) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| ModelError::io(dir, e))?;
    let weights = dir.join(WEIGHTS_FILE);
    let tmp = temp_path(&weights);
    let mut store = BurnpackStore::from_file(&tmp)
        .auto_extension(false)
        .overwrite(true);
    // `valid()` first: batch norm's running statistics are updated lazily
    // during training and only settled when read; saving the raw training
    // module could write stale ones.
    net.valid()
        .save_into(&mut store)
        .map_err(|e| ModelError::Weights {
            path: weights.clone(),
            reason: e.to_string(),
        })?;
    std::fs::rename(&tmp, &weights).map_err(|e| ModelError::io(&weights, e))?;
    let text = serde_json::to_string_pretty(config).map_err(|e| ModelError::Json {
        path: dir.join(CONFIG_FILE),
        reason: e.to_string(),
    })?;
    write_atomic(&dir.join(CONFIG_FILE), (text + "\n").as_bytes())
}

/// Loads weights from a burnpack file into `net`, which must have exactly
/// the file's tensors with the same shapes.
///
/// # Errors
/// [`ModelError::Weights`] for a missing, truncated or corrupt file, a
/// tensor of another shape, a tensor the network lacks or one the file lacks.
pub fn load_weights(net: &mut FakpNet, path: &Path) -> Result<()> {
    let err = |reason: String| ModelError::Weights {
        path: path.to_owned(),
        reason,
    };
    if !path.is_file() {
        return Err(err("no such file".into()));
    }
    let bytes = std::fs::read(path).map_err(|e| ModelError::io(path, e))?;
    let mut store = BurnpackStore::from_bytes(Some(burn::tensor::Bytes::from_bytes_vec(bytes)))
        .allow_partial(true)
        .validate(false);
    // burn's readers are not guaranteed panic-free on corrupt input; a
    // corrupt file must still come back as an error.
    let result =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| net.load_from(&mut store)));
    let result = match result {
        Ok(r) => r.map_err(|e| err(e.to_string()))?,
        Err(_) => return Err(err("the file is corrupt (the reader failed)".into())),
    };
    if let Some(first) = result.errors.first() {
        return Err(err(format!(
            "{} tensors do not fit the network (e.g. {first:?}): the weights were trained for another config",
            result.errors.len()
        )));
    }
    if !result.missing.is_empty() {
        return Err(err(format!(
            "{} tensors of the network are missing, e.g. {:?}: the weights were trained for another config",
            result.missing.len(),
            result.missing[0].0
        )));
    }
    if !result.unused.is_empty() {
        return Err(err(format!(
            "{} tensors in the file have no place in the network, e.g. {:?}: the weights were trained for another config",
            result.unused.len(),
            result.unused[0]
        )));
    }
    Ok(())
}

/// Loads the ResNet of `net`'s RGB branch from torchvision ImageNet weights
/// in a SafeTensors file (`conv1.weight`, `bn1.weight`, `layer1.0.conv1.weight`,
/// `layer2.0.downsample.0.weight`, ...; `fc.*` is ignored). The config's
/// ResNet must have torchvision's shapes (`paper`: ResNet34).
///
/// To make the file from PyTorch (two lines):
///
/// ```text
/// import torch, torchvision, safetensors.torch as st
/// st.save_file(torchvision.models.resnet34(weights="IMAGENET1K_V1").state_dict(), "resnet34.safetensors")
/// ```
///
/// # Errors
/// [`ModelError::InvalidConfig`] when the network has no RGB branch;
/// [`ModelError::Weights`] for a bad file, missing tensors or shapes that
/// differ.
pub fn load_imagenet_resnet(net: &mut FakpNet, path: &Path) -> Result<usize> {
    let err = |reason: String| ModelError::Weights {
        path: path.to_owned(),
        reason,
    };
    let Some(rgb) = net.rgb.as_mut() else {
        return Err(ModelError::InvalidConfig(
            "ImageNet weights need the RGB branch (rgb: true)".into(),
        ));
    };
    if !path.is_file() {
        return Err(err("no such file".into()));
    }
    let mut store = SafetensorsStore::from_file(path)
        .with_from_adapter(PyTorchToBurnAdapter)
        .with_key_remapping(r"downsample\.0\.", "downsample.conv.")
        .with_key_remapping(r"downsample\.1\.", "downsample.bn.")
        .allow_partial(true)
        .validate(true);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        rgb.resnet.load_from(&mut store)
    }));
    let result = match result {
        Ok(r) => r.map_err(|e| err(e.to_string()))?,
        Err(_) => return Err(err("the file is corrupt (the reader failed)".into())),
    };
    if !result.errors.is_empty() {
        return Err(err(format!("{:?}", result.errors)));
    }
    // BatchNorm's `num_batches_tracked` has no burn counterpart; every
    // learnt tensor must be found.
    if let Some((name, _)) = result.missing.first() {
        return Err(err(format!(
            "{} ResNet tensors are not in the file, e.g. {name:?}",
            result.missing.len()
        )));
    }
    Ok(result.applied.len())
}

/// A trained FAKP-Net ready for inference: its config, its weights in
/// inference mode (batch norm on running statistics, no dropout) and the
/// device it runs on.
#[derive(Debug)]
pub struct FakpModel {
    config: FakpConfig,
    net: FakpNet,
    device: Device,
    name: String,
}

impl FakpModel {
    /// Wraps a network (moved to inference mode).
    pub fn new(config: FakpConfig, net: &FakpNet, device: Device) -> Self {
        FakpModel {
            name: config.name.clone(),
            net: net.valid().to_device(&device),
            config,
            device,
        }
    }

    /// Loads a model folder onto [`default_device`].
    ///
    /// # Errors
    /// [`ModelError::Io`] / [`ModelError::Json`] / [`ModelError::Version`]
    /// for the config; [`ModelError::Weights`] for the weights.
    pub fn load(dir: &Path) -> Result<Self> {
        Self::load_on(dir, default_device())
    }

    /// Loads a model folder onto `device`.
    ///
    /// # Errors
    /// As [`FakpModel::load`].
    pub fn load_on(dir: &Path, device: Device) -> Result<Self> {
        if !dir.is_dir() {
            return Err(ModelError::io(
                dir,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "not a model folder (no such directory)",
                ),
            ));
        }
        let config = read_config(&dir.join(CONFIG_FILE))?;
        let mut net = FakpNet::new(&config, &device)?;
        load_weights(&mut net, &dir.join(WEIGHTS_FILE))?;
        let mut m = FakpModel::new(config, &net, device);
        m.name = dir.display().to_string();
        Ok(m)
    }

    /// The config.
    pub fn config(&self) -> &FakpConfig {
        &self.config
    }

    /// The network (inference mode).
    pub fn net(&self) -> &FakpNet {
        &self.net
    }
}

impl FakpModel {
    /// The prediction as the network gives it, before the side decoding of
    /// [`AffordanceNetwork::predict`], with the side head's probabilities
    /// in [`Prediction::sides`] (`None` without a side head).
    ///
    /// # Errors
    /// As [`AffordanceNetwork::predict`].
    pub fn predict_raw(&self, input: &NetworkInput) -> Result<Prediction> {
        let batch = Batch::new(&self.config, &[input], &self.device)?;
        let mut out = self.net.forward(&batch);
        if let Some(b) = &self.config.class_logit_bias {
            let bias =
                Tensor::<2>::from_data(TensorData::new(b.clone(), [1, b.len()]), &self.device);
            out.logits = out.logits + bias;
        }
        to_prediction(out, input.len())
    }
}

impl AffordanceNetwork for FakpModel {
    /// The network's prediction; with a side head, read as
    /// [`FakpConfig::side_decoding`] says: the offsets as given and the
    /// sides kept for [`crate::orient_regions`] after voting (the
    /// default), near / far offsets named by the head first
    /// ([`name_pairs`]), or the side head dropped (`raw`).
    fn predict(&self, input: &NetworkInput) -> Result<Prediction> {
        let mut p = self.predict_raw(input)?;
        match self.config.side_decoding.unwrap_or(SideDecoding::Orient) {
            SideDecoding::Orient => {}
            SideDecoding::NearFar => {
                if let Some(s) = p.sides.take() {
                    name_pairs(&mut p, &s)?;
                    p.sides = Some(s);
                }
            }
            SideDecoding::Raw => p.sides = None,
        }
        Ok(p)
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

/// Loads a model folder as a boxed [`AffordanceNetwork`].
///
/// # Errors
/// As [`FakpModel::load`].
pub fn load_model(dir: impl AsRef<Path>) -> Result<Box<dyn AffordanceNetwork>> {
    Ok(Box::new(FakpModel::load(dir.as_ref())?))
}
