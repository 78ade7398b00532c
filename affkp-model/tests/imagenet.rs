//! ImageNet initialisation: torchvision-named ResNet tensors in a
//! SafeTensors file (written here by hand) land on the right layers.

use affkp_model::{FakpConfig, FakpNet, ModelError, default_device, load_imagenet_resnet};

/// Writes a SafeTensors file: 8-byte little-endian header length, the JSON
/// header, then the raw little-endian data.
fn write_safetensors(path: &std::path::Path, tensors: &[(String, Vec<usize>, Vec<f32>)]) {
    let mut header = serde_json::Map::new();
    let mut data = Vec::new();
    for (name, shape, values) in tensors {
        let start = data.len();
        for v in values {
            data.extend_from_slice(&v.to_le_bytes());
        }
        header.insert(
            name.clone(),
            serde_json::json!({"dtype": "F32", "shape": shape, "data_offsets": [start, data.len()]}),
        );
    }
    let h = serde_json::to_vec(&serde_json::Value::Object(header)).unwrap();
    let mut out = (h.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(&h);
    out.extend_from_slice(&data);
    std::fs::write(path, out).unwrap();
}

/// torchvision's ResNet tensor names and shapes for `c` (BasicBlocks).
fn torchvision_tensors(c: &FakpConfig) -> Vec<(String, Vec<usize>, Vec<f32>)> {
    let mut t = Vec::new();
    let mut k = 0f32;
    let mut push = |name: String, shape: Vec<usize>| {
        let n: usize = shape.iter().product();
        k += 1.0;
        let base = k;
        t.push((
            name,
            shape,
            (0..n).map(|i| base + i as f32 * 1e-4).collect(),
        ));
    };
    let bn = |push: &mut dyn FnMut(String, Vec<usize>), p: &str, ch: usize| {
        for s in ["weight", "bias", "running_mean", "running_var"] {
            push(format!("{p}.{s}"), vec![ch]);
        }
    };
    push("conv1.weight".into(), vec![c.resnet_stem, 3, 7, 7]);
    bn(&mut push, "bn1", c.resnet_stem);
    let mut c_in = c.resnet_stem;
    for (l, (&w, &n)) in c.resnet_widths.iter().zip(&c.resnet_blocks).enumerate() {
        for b in 0..n {
            let p = format!("layer{}.{b}", l + 1);
            let ci = if b == 0 { c_in } else { w };
            push(format!("{p}.conv1.weight"), vec![w, ci, 3, 3]);
            bn(&mut push, &format!("{p}.bn1"), w);
            push(format!("{p}.conv2.weight"), vec![w, w, 3, 3]);
            bn(&mut push, &format!("{p}.bn2"), w);
            if b == 0 && (l == 1 || ci != w) {
                push(format!("{p}.downsample.0.weight"), vec![w, ci, 1, 1]);
                bn(&mut push, &format!("{p}.downsample.1"), w);
            }
        }
        c_in = w;
    }
    push("fc.weight".into(), vec![10, c_in]);
    push("fc.bias".into(), vec![10]);
    t
}

fn values<const D: usize>(t: affkp_model::burn::tensor::Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap()
}

#[test]
fn torchvision_names_map_onto_the_resnet() {
    let c = FakpConfig::small();
    let tensors = torchvision_tensors(&c);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("resnet.safetensors");
    write_safetensors(&path, &tensors);
    let mut net = FakpNet::new(&c, &default_device()).unwrap();
    let applied = load_imagenet_resnet(&mut net, &path).unwrap();
    assert_eq!(applied, tensors.len() - 2, "every tensor but fc.* lands");
    let get = |name: &str| tensors.iter().find(|t| t.0 == name).unwrap().2.clone();
    let r = &net.rgb.as_ref().unwrap().resnet;
    assert_eq!(values(r.conv1.weight.val()), get("conv1.weight"));
    assert_eq!(values(r.bn1.gamma.val()), get("bn1.weight"));
    assert_eq!(values(r.bn1.beta.val()), get("bn1.bias"));
    assert_eq!(
        values(r.layer3[1].conv2.weight.val()),
        get("layer3.1.conv2.weight")
    );
    let ds = r.layer2[0].downsample.as_ref().unwrap();
    assert_eq!(
        values(ds.conv.weight.val()),
        get("layer2.0.downsample.0.weight")
    );
    assert_eq!(
        values(ds.bn.gamma.val()),
        get("layer2.0.downsample.1.weight")
    );
}

#[test]
fn a_file_without_a_layer_or_of_another_shape_is_an_error() {
    let c = FakpConfig::small();
    let dir = tempfile::tempdir().unwrap();
    let mut tensors = torchvision_tensors(&c);
    tensors.retain(|t| t.0 != "layer4.1.conv1.weight");
    let path = dir.path().join("partial.safetensors");
    write_safetensors(&path, &tensors);
    let mut net = FakpNet::new(&c, &default_device()).unwrap();
    let e = load_imagenet_resnet(&mut net, &path).unwrap_err();
    assert!(matches!(e, ModelError::Weights { .. }), "{e}");
    assert!(e.to_string().contains("layer4.1.conv1"), "{e}");

    // ResNet34 weights into the small ResNet: shapes differ.
    let mut big = torchvision_tensors(&FakpConfig::paper());
    big.truncate(3);
    let path = dir.path().join("big.safetensors");
    write_safetensors(&path, &big);
    assert!(load_imagenet_resnet(&mut net, &path).is_err());
    assert!(load_imagenet_resnet(&mut net, &dir.path().join("none.safetensors")).is_err());
}
