//! Image input and output nodes against files: PNG, JPEG, TIFF at 8 and 16 bits decoded
//! from sRGB to linear, EXR kept raw, outputs written atomically, inputs never overwritten.

use std::path::{Path, PathBuf};

use image::{ImageBuffer, Rgb, Rgba};
use warpgraph_graph::{Graph, PortType};
use warpgraph_runtime::image_io::{self, Encoding, SaveOptions, srgb_to_linear};
use warpgraph_runtime::testing::project_engine;
use warpgraph_runtime::{EngineError, ImageData, Request};
use warpgraph_tests::{engine_for, read_port};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "warpgraph-image-files-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Loads `path` through an image-input node on the GPU and reads it back.
fn load_on_gpu(path: &Path, kind: &str, port: &str) -> ImageData {
    let text = format!(
        r#"(version: 1, nodes: [(id: "in", kind: "{kind}", params: {{"path": "{}"}})])"#,
        path.display()
    );
    read_port(
        &mut engine_for(&text, Path::new("."), &[]),
        &format!("in.{port}"),
    )
}

#[test]
fn eight_bit_png_and_tiff_are_decoded_from_srgb_to_linear() {
    let dir = scratch("png8");
    let img: ImageBuffer<Rgb<u8>, _> =
        ImageBuffer::from_fn(5, 3, |x, y| Rgb([(x * 60) as u8, (y * 100) as u8, 255]));
    for name in ["a.png", "a.tif"] {
        let path = dir.join(name);
        img.save(&path).unwrap();
        let gpu = load_on_gpu(&path, "image_input", "image");
        assert_eq!((gpu.width, gpu.height, gpu.channels), (5, 3, 4));
        let p = gpu.get(2, 1);
        assert!(
            (p[0] - srgb_to_linear(120.0 / 255.0)).abs() < 1e-6,
            "{name}: {p:?}"
        );
        assert!(
            (p[1] - srgb_to_linear(100.0 / 255.0)).abs() < 1e-6,
            "{name}: {p:?}"
        );
        assert_eq!(p[2], 1.0);
        assert_eq!(p[3], 1.0, "no alpha channel reads as opaque");
    }
}

#[test]
fn sixteen_bit_png_keeps_its_precision_and_alpha() {
    let dir = scratch("png16");
    let path = dir.join("a.png");
    let img: ImageBuffer<Rgba<u16>, _> = ImageBuffer::from_fn(4, 4, |x, y| {
        Rgba([(x * 10000 + 1) as u16, 65535, 0, (y * 20000) as u16])
    });
    img.save(&path).unwrap();
    let gpu = load_on_gpu(&path, "image_input", "image");
    let p = gpu.get(3, 2);
    assert!(
        (p[0] - srgb_to_linear(30001.0 / 65535.0)).abs() < 1e-6,
        "{p:?}"
    );
    assert!(
        (p[3] - 40000.0 / 65535.0).abs() < 1e-6,
        "alpha stays linear: {p:?}"
    );
}

#[test]
fn jpeg_decodes_to_linear_colour() {
    let dir = scratch("jpeg");
    let path = dir.join("a.jpg");
    let img: ImageBuffer<Rgb<u8>, _> = ImageBuffer::from_fn(16, 16, |_, _| Rgb([128, 128, 128]));
    img.save(&path).unwrap();
    let gpu = load_on_gpu(&path, "image_input", "image");
    // JPEG is lossy; a flat grey survives within a code value or two.
    assert!(
        (gpu.get(8, 8)[0] - srgb_to_linear(128.0 / 255.0)).abs() < 0.01,
        "{:?}",
        gpu.get(8, 8)
    );
}

#[test]
fn masks_are_read_linearly_as_one_channel() {
    let dir = scratch("mask");
    let path = dir.join("m.png");
    let img: ImageBuffer<image::Luma<u8>, _> =
        ImageBuffer::from_fn(3, 2, |x, _| image::Luma([(x * 100) as u8]));
    img.save(&path).unwrap();
    let gpu = load_on_gpu(&path, "mask_input", "mask");
    assert_eq!(gpu.channels, 1);
    assert!(
        (gpu.get(2, 0)[0] - 200.0 / 255.0).abs() < 1e-6,
        "{:?}",
        gpu.get(2, 0)
    );
}

#[test]
fn exr_round_trips_raw_float_values() {
    let dir = scratch("exr");
    let path = dir.join("a.exr");
    let data = ImageData::from_fn(6, 4, 4, |x, y| {
        [x as f32 * 3.5 - 4.0, y as f32 * 100.0, 1e-4, 2.0]
    });
    image_io::save_image(&path, &data, PortType::Color, SaveOptions::default()).unwrap();
    let back = image_io::load_image(&path, PortType::Color, Encoding::Srgb).unwrap();
    assert_eq!(back, data, "EXR is linear and lossless");
    let gpu = load_on_gpu(&path, "image_input", "image");
    assert_eq!(gpu, data);
    // A scalar field is written as grey (its value in R, G and B) and read back as itself.
    let scalar = ImageData::from_fn(5, 3, 1, |x, y| [x as f32 - 2.5 * y as f32, 0.0, 0.0, 0.0]);
    let path = dir.join("s.exr");
    image_io::save_image(&path, &scalar, PortType::Scalar, SaveOptions::default()).unwrap();
    let back = image_io::load_image(&path, PortType::Scalar, Encoding::Srgb).unwrap();
    assert_eq!(back, scalar);
}

#[test]
fn png_output_encodes_srgb_at_8_and_16_bits() {
    let dir = scratch("out");
    let data = ImageData::from_fn(3, 1, 4, |x, _| [x as f32 * 0.25, 0.5, 1.5, 1.0]);
    for bits in [8u8, 16] {
        let path = dir.join(format!("o{bits}.png"));
        image_io::save_image(
            &path,
            &data,
            PortType::Color,
            SaveOptions {
                bits,
                ..SaveOptions::default()
            },
        )
        .unwrap();
        let back = image_io::load_image(&path, PortType::Color, Encoding::Srgb).unwrap();
        let tolerance = if bits == 8 { 0.01 } else { 1e-4 };
        for x in 0..3 {
            let (want, got) = (data.get(x, 0), back.get(x, 0));
            assert!(
                (want[0] - got[0]).abs() < tolerance,
                "{bits} bits: {want:?} vs {got:?}"
            );
            assert!((got[2] - 1.0).abs() < 1e-6, "values above 1 clamp: {got:?}");
        }
    }
}

#[test]
fn an_image_output_node_writes_its_file_and_refuses_to_overwrite_an_input() {
    let dir = scratch("sink");
    let input = dir.join("in.png");
    let img: ImageBuffer<Rgb<u8>, _> =
        ImageBuffer::from_fn(8, 8, |x, _| Rgb([(x * 30) as u8, 0, 0]));
    img.save(&input).unwrap();
    let graph = |out: &str| {
        format!(
            r#"(version: 1,
                nodes: [(id: "in", kind: "image_input", params: {{"path": "in.png"}}),
                        (id: "blur", kind: "gaussian_blur"),
                        (id: "save", kind: "image_output", params: {{"path": "{out}", "bits": "16"}})],
                edges: [(from: "in.image", to: "blur.input"), (from: "blur.output", to: "save.image")])"#
        )
    };
    let mut engine = project_engine();
    engine.set_graph(
        Graph::from_ron(&graph("out.png"), Path::new("g.ron")).unwrap(),
        &dir,
    );
    let report = engine
        .evaluate(&Request {
            sinks: true,
            ..Request::default()
        })
        .unwrap();
    assert_eq!(report.written, vec![dir.join("out.png")]);
    let written = image::open(dir.join("out.png")).unwrap();
    assert_eq!(written.color(), image::ColorType::Rgba16);

    let before = std::fs::read(&input).unwrap();
    engine.set_graph(
        Graph::from_ron(&graph("in.png"), Path::new("g.ron")).unwrap(),
        &dir,
    );
    let err = engine
        .evaluate(&Request {
            sinks: true,
            ..Request::default()
        })
        .unwrap_err();
    assert!(
        matches!(err, EngineError::WouldOverwriteInput { .. }),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&input).unwrap(),
        before,
        "the input is untouched"
    );
}

#[test]
fn a_missing_or_corrupt_file_is_an_error_naming_node_and_file() {
    let dir = scratch("bad");
    let path = dir.join("broken.png");
    std::fs::write(&path, b"not a png at all").unwrap();
    for file in [path.clone(), dir.join("absent.png")] {
        let text = format!(
            r#"(version: 1, nodes: [(id: "photo", kind: "image_input", params: {{"path": "{}"}})])"#,
            file.display()
        );
        let mut engine = project_engine();
        engine.set_graph(
            Graph::from_ron(&text, Path::new("t.ron")).unwrap(),
            Path::new("."),
        );
        let err = engine
            .evaluate(&Request {
                read: vec!["photo.image".parse().unwrap()],
                ..Request::default()
            })
            .unwrap_err();
        let message = err.to_string();
        assert!(message.starts_with("node `photo`:"), "{message}");
        assert!(message.contains(&file.display().to_string()), "{message}");
    }
}

/// Values of a one-channel test field, known in closed form.
fn field_value(x: u32, y: u32) -> f32 {
    x as f32 * 0.25 - y as f32 * 1.5 + 100.0
}

#[test]
fn one_channel_exr_and_float_tiff_are_read_as_scalars_and_grey() {
    let dir = scratch("grey-float");
    let (w, h) = (7u32, 5u32);
    let values: Vec<f32> = (0..h)
        .flat_map(|y| (0..w).map(move |x| field_value(x, y)))
        .collect();

    // Written by the exr crate directly, one channel named Y (no R, G or B).
    let exr_path = dir.join("heights.exr");
    {
        use exr::prelude::*;
        let channel = AnyChannel::new("Y", FlatSamples::F32(values.clone()));
        let image = Image::from_channels(
            (w as usize, h as usize),
            AnyChannels::sort(SmallVec::from_vec(vec![channel])),
        );
        image.write().to_file(&exr_path).unwrap();
    }
    // Written by the tiff crate directly, 32-bit float grey.
    let tiff_path = dir.join("heights.tif");
    {
        let file = std::fs::File::create(&tiff_path).unwrap();
        let mut encoder = tiff::encoder::TiffEncoder::new(file).unwrap();
        encoder
            .write_image::<tiff::encoder::colortype::Gray32Float>(w, h, &values)
            .unwrap();
    }
    for path in [&exr_path, &tiff_path] {
        let scalar = load_on_gpu(path, "scalar_input", "scalar");
        assert_eq!(
            (scalar.width, scalar.height, scalar.channels),
            (w, h, 1),
            "{path:?}"
        );
        for y in 0..h {
            for x in 0..w {
                assert_eq!(
                    scalar.get(x, y)[0],
                    field_value(x, y),
                    "{path:?} at {x},{y}"
                );
            }
        }
        let colour = image_io::load_image(path, PortType::Color, Encoding::Srgb).unwrap();
        assert_eq!(colour.get(3, 2), {
            let v = field_value(3, 2);
            [v, v, v, 1.0]
        });
        let err = image_io::load_image(path, PortType::Vector, Encoding::Linear).unwrap_err();
        assert!(err.to_string().contains("needs two"), "{err}");
    }
}

#[test]
fn an_input_file_changed_on_disk_is_read_again_and_what_depends_on_it_reruns() {
    let dir = scratch("changed");
    let path = dir.join("in.png");
    let write = |value: u8| {
        ImageBuffer::from_pixel(8, 6, Rgb([value, value, value]))
            .save(&path)
            .unwrap()
    };
    write(0);
    let text = format!(
        r#"(version: 1, nodes: [(id: "in", kind: "image_input", params: {{"path": "{}"}}),
            (id: "blur", kind: "gaussian_blur")],
           edges: [(from: "in.image", to: "blur.input")])"#,
        path.display()
    );
    let mut engine = engine_for(&text, Path::new("."), &[]);
    let dark = read_port(&mut engine, "blur.output");
    assert_eq!(dark.get(3, 3)[0], 0.0);
    let request = Request {
        read: vec!["blur.output".parse().unwrap()],
        ..Request::default()
    };
    let unchanged = engine.evaluate(&request).unwrap();
    assert!(unchanged.ran.is_empty(), "{:?}", unchanged.ran_ids());
    // A 255 grey written over it (a different size on disk, and a later time).
    write(255);
    let later = std::time::SystemTime::now() + std::time::Duration::from_secs(5);
    std::fs::File::options()
        .write(true)
        .open(&path)
        .unwrap()
        .set_modified(later)
        .unwrap();
    let report = engine.evaluate(&request).unwrap();
    assert_eq!(report.ran_ids(), ["in", "blur"]);
    let bright = &report.images[&"blur.output".parse().unwrap()];
    assert!(
        (bright.get(3, 3)[0] - 1.0).abs() < 1e-6,
        "{:?}",
        bright.get(3, 3)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn srgb_conversion_meets_its_published_values() {
    // IEC 61966-2-1: ((v + 0.055) / 1.055)^2.4 above 0.04045.
    assert!((srgb_to_linear(0.5) - 0.214041).abs() < 1e-6);
    assert!((srgb_to_linear(128.0 / 255.0) - 0.215861).abs() < 1e-6);
    assert!((srgb_to_linear(0.04045) - 0.04045 / 12.92).abs() < 1e-7);
    // An 8-bit PNG of code 128 made here decodes on the GPU to the same published value.
    let dir = scratch("srgb-known");
    let path = dir.join("grey.png");
    let img: ImageBuffer<Rgb<u8>, _> = ImageBuffer::from_fn(2, 2, |_, _| Rgb([128, 128, 128]));
    img.save(&path).unwrap();
    let gpu = load_on_gpu(&path, "image_input", "image");
    assert!(
        (gpu.get(1, 1)[0] - 0.215861).abs() < 1e-6,
        "{:?}",
        gpu.get(1, 1)
    );
}

/// Decodes a PNG with the `png` crate directly: a decoder path the project does not use.
fn decode_png(path: &Path) -> (png::BitDepth, png::ColorType, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buffer = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buffer).unwrap();
    buffer.truncate(info.buffer_size());
    (info.bit_depth, info.color_type, buffer)
}

#[test]
fn a_png_the_project_writes_reads_back_through_another_decoder_with_the_published_codes() {
    let dir = scratch("png-independent");
    // Linear 0.215861 and 0.214041 are sRGB 128 / 255 and 0.5; 0 and 1 are the ends.
    let image = ImageData::from_fn(4, 1, 4, |x, _| {
        let v = [0.0, 0.215861, 0.214041, 1.0][x as usize];
        [v, v, v, 1.0]
    });
    let eight = dir.join("eight.png");
    image_io::save_image(&eight, &image, PortType::Color, SaveOptions::default()).unwrap();
    let (depth, colour, bytes) = decode_png(&eight);
    assert_eq!(
        (depth, colour),
        (png::BitDepth::Eight, png::ColorType::Rgba)
    );
    let reds: Vec<u8> = bytes.chunks(4).map(|p| p[0]).collect();
    // 0.5 * 255 = 127.5: either neighbour is a correct rounding of sRGB 0.5.
    assert_eq!(&reds[..2], &[0, 128]);
    assert!(reds[2] == 127 || reds[2] == 128, "{reds:?}");
    assert_eq!(reds[3], 255);
    assert!(bytes.chunks(4).all(|p| p[3] == 255), "opaque");

    let sixteen = dir.join("sixteen.png");
    let options = SaveOptions {
        bits: 16,
        ..SaveOptions::default()
    };
    image_io::save_image(&sixteen, &image, PortType::Color, options).unwrap();
    let (depth, _, bytes) = decode_png(&sixteen);
    assert_eq!(depth, png::BitDepth::Sixteen);
    let reds: Vec<u16> = bytes
        .chunks(8)
        .map(|p| u16::from_be_bytes([p[0], p[1]]))
        .collect();
    // sRGB 128 / 255 is 32896 / 65535; sRGB 0.5 is 32767.5 / 65535.
    assert!(reds[1].abs_diff(32896) <= 1, "{reds:?}");
    assert!(reds[2].abs_diff(32768) <= 1, "{reds:?}");
    assert_eq!((reds[0], reds[3]), (0, 65535));
}
