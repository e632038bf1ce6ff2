//! Golden test against PyTorch: `fixtures/gru_torch_H16.safetensors` (dilate.md §5.2) holds a
//! seeded `torch.nn.GRU(4 → 16, batch_first=True)` + `Linear(16 → 1)`, inputs, hidden states,
//! outputs, an MSE loss and every parameter gradient, all produced by PyTorch.

use ftfof_model::io::read_f32_tensor;
use ftfof_model::{Gru, GruTape, GruWorkspace, ModelError, TENSOR_NAMES};
use safetensors::SafeTensors;

const FIXTURE: &[u8] = include_bytes!("fixtures/gru_torch_H16.safetensors");

fn tensor(name: &str) -> (Vec<usize>, Vec<f32>) {
    let st = SafeTensors::deserialize(FIXTURE).unwrap();
    read_f32_tensor(&st, name, None).unwrap()
}

fn max_abs(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn forward_matches_pytorch() {
    let model = Gru::from_safetensors(FIXTURE).unwrap();
    assert_eq!((model.input_size(), model.hidden_size()), (4, 16));
    let (xs, x) = tensor("x");
    assert_eq!(xs, [3, 30, 4]);
    let (_, y_ref) = tensor("y");
    let (_, hs_ref) = tensor("hs");
    let (b, t) = (3, 30);
    let mut ws = GruWorkspace::new();
    let mut y = vec![0.0; b * t];
    let mut hs = vec![0.0; b * t * 16];
    model
        .forward_with_hidden(&x, b, t, &mut y, &mut hs, &mut ws)
        .unwrap();
    let ey = max_abs(&y, &y_ref);
    let eh = max_abs(&hs, &hs_ref);
    eprintln!("max |y - torch| = {ey:e}, max |h - torch| = {eh:e}");
    assert!(ey < 1e-6, "output error {ey}");
    assert!(eh < 1e-6, "hidden error {eh}");
    // Plain forward, reused workspace, and the threaded forward agree bit for bit.
    let mut y2 = vec![0.0; b * t];
    model.forward(&x, b, t, &mut y2, &mut ws).unwrap();
    assert_eq!(y, y2);
    let mut wss = vec![GruWorkspace::new(), GruWorkspace::new()];
    let mut y3 = vec![0.0; b * t];
    model.forward_parallel(&x, b, t, &mut y3, &mut wss).unwrap();
    assert_eq!(y, y3);
    // The training forward gives the same outputs.
    let mut tape = GruTape::new();
    let mut y4 = vec![0.0; b * t];
    model.forward_train(&x, b, t, &mut y4, &mut tape).unwrap();
    assert_eq!(y, y4);
}

#[test]
fn mse_gradients_match_pytorch() {
    let model = Gru::from_safetensors(FIXTURE).unwrap();
    let (_, x) = tensor("x");
    let (_, yt) = tensor("yt");
    let (_, loss_ref) = tensor("loss");
    let (b, t) = (3, 30);
    let mut tape = GruTape::new();
    let mut y = vec![0.0; b * t];
    model.forward_train(&x, b, t, &mut y, &mut tape).unwrap();
    let count = (b * t) as f32;
    let loss: f32 = y
        .iter()
        .zip(&yt)
        .map(|(p, q)| (p - q) * (p - q))
        .sum::<f32>()
        / count;
    assert!(
        (loss - loss_ref[0]).abs() < 1e-6,
        "{loss} vs {}",
        loss_ref[0]
    );
    let dy: Vec<f32> = y
        .iter()
        .zip(&yt)
        .map(|(p, q)| 2.0 * (p - q) / count)
        .collect();
    let mut grads = Gru::zeros(4, 16).unwrap();
    model.backward(&x, &dy, &mut tape, &mut grads).unwrap();
    for (name, g) in TENSOR_NAMES.iter().zip(grads.tensors()) {
        let (_, want) = tensor(&format!("grad.{name}"));
        let scale = want.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        let err = max_abs(g, &want);
        eprintln!("{name}: max |grad - torch| = {err:e} (scale {scale:e})");
        assert!(scale > 1e-4, "{name}: degenerate reference gradient");
        assert!(err < 1e-6, "{name}: gradient error {err} (scale {scale})");
    }
}

#[test]
fn roundtrip_and_wrong_files() {
    let model = Gru::from_safetensors(FIXTURE).unwrap();
    let bytes = model.to_safetensors().unwrap();
    assert_eq!(Gru::from_safetensors(&bytes).unwrap(), model);

    // A file with one tensor of the wrong shape / missing / wrong dtype names that tensor.
    use safetensors::{Dtype, tensor::TensorView};
    let build = |skip: &str, replace: Option<(&str, Dtype, Vec<usize>)>| {
        let shapes = model.shapes();
        let mut owned: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::new();
        for ((name, shape), t) in TENSOR_NAMES.iter().zip(shapes).zip(model.tensors()) {
            if *name == skip {
                continue;
            }
            let (dt, shape) = match &replace {
                Some((n, dt, s)) if n == name => (*dt, s.clone()),
                _ => (Dtype::F32, shape),
            };
            let count: usize = shape.iter().product();
            let bytes: Vec<u8> = match dt {
                Dtype::F32 => (0..count)
                    .flat_map(|i| t[i % t.len()].to_le_bytes())
                    .collect(),
                _ => (0..count)
                    .flat_map(|i| f64::from(t[i % t.len()]).to_le_bytes())
                    .collect(),
            };
            owned.push((name.to_string(), dt, shape, bytes));
        }
        let views: Vec<_> = owned
            .iter()
            .map(|(n, dt, s, b)| (n.clone(), TensorView::new(*dt, s.clone(), b).unwrap()))
            .collect();
        safetensors::serialize(views, None).unwrap()
    };
    match Gru::from_safetensors(&build("head.bias", None)) {
        Err(ModelError::MissingTensor { name }) => assert_eq!(name, "head.bias"),
        other => panic!("{other:?}"),
    }
    match Gru::from_safetensors(&build("", Some(("head.weight", Dtype::F32, vec![1, 15])))) {
        Err(ModelError::WrongShape {
            name,
            expected,
            got,
        }) => {
            assert_eq!(name, "head.weight");
            assert_eq!(expected, [1, 16]);
            assert_eq!(got, [1, 15]);
        }
        other => panic!("{other:?}"),
    }
    match Gru::from_safetensors(&build(
        "",
        Some(("gru.weight_hh_l0", Dtype::F32, vec![48, 15])),
    )) {
        Err(ModelError::WrongShape { name, .. }) => assert_eq!(name, "gru.weight_hh_l0"),
        other => panic!("{other:?}"),
    }
    match Gru::from_safetensors(&build(
        "",
        Some(("gru.weight_ih_l0", Dtype::F32, vec![47, 4])),
    )) {
        Err(ModelError::WrongShape { name, .. }) => assert_eq!(name, "gru.weight_ih_l0"),
        other => panic!("{other:?}"),
    }
    match Gru::from_safetensors(&build("", Some(("gru.bias_ih_l0", Dtype::F64, vec![48])))) {
        Err(ModelError::WrongDtype { name, .. }) => assert_eq!(name, "gru.bias_ih_l0"),
        other => panic!("{other:?}"),
    }
    assert!(Gru::from_safetensors(b"not a safetensors file").is_err());
}

#[test]
fn bad_shapes_are_errors() {
    let model = Gru::from_safetensors(FIXTURE).unwrap();
    let mut ws = GruWorkspace::new();
    let mut y = vec![0.0; 6];
    let e = model
        .forward(&[0.0; 23], 2, 3, &mut y, &mut ws)
        .unwrap_err();
    assert!(e.to_string().contains("[2, 3, 4]"), "{e}");
    let mut x = vec![0.0; 24];
    x[13] = f32::INFINITY;
    let e = model
        .forward(&x, 2, 3, &mut y, &mut ws)
        .unwrap_err()
        .to_string();
    assert!(e.contains("row 1") && e.contains("index 1"), "{e}");
    assert!(
        model
            .forward(&[0.0; 24], 2, 3, &mut [0.0; 5], &mut ws)
            .is_err()
    );
    assert!(model.forward(&[], 0, 3, &mut [], &mut ws).is_err());
    assert!(
        model
            .forward_parallel(&[0.0; 24], 2, 3, &mut y, &mut [])
            .is_err()
    );
    let mut tape = GruTape::new();
    let mut g = Gru::zeros(4, 16).unwrap();
    assert!(
        model
            .backward(&[0.0; 24], &[0.0; 6], &mut tape, &mut g)
            .is_err()
    );
    assert!(Gru::zeros(0, 3).is_err());
}
