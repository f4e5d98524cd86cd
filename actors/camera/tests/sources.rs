//! The file-backed sources on images written by the test itself.

use camera::{CameraError, DirectorySource, FrameSource, ImageSource, VideoSource};
use opencv::core::{CV_8UC3, Mat, Scalar, Vector};
use opencv::imgcodecs;
use opencv::prelude::*;
use std::path::PathBuf;

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("camera-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(path: &std::path::Path, level: f64) {
    let m = Mat::new_rows_cols_with_default(12, 16, CV_8UC3, Scalar::all(level)).unwrap();
    assert!(imgcodecs::imwrite(path.to_str().unwrap(), &m, &Vector::new()).unwrap());
}

#[test]
fn directory_in_name_order_and_loops() {
    let d = tmpdir("dir");
    write(&d.join("b.png"), 20.0);
    write(&d.join("a.png"), 10.0);
    std::fs::write(d.join("notes.txt"), "not an image").unwrap();
    let mut src = DirectorySource::open(&d, true).unwrap();
    let mut got = Vec::new();
    for _ in 0..3 {
        let f = src.next_frame().unwrap().unwrap();
        got.push((
            f.seq,
            f.source.clone(),
            *f.image.at_2d::<opencv::core::Vec3b>(0, 0).unwrap(),
        ));
        assert_eq!((f.width(), f.height()), (16, 12));
    }
    assert_eq!(got[0].0, 0);
    assert_eq!(got[2].0, 2);
    assert!(got[0].1.ends_with("a.png") && got[1].1.ends_with("b.png") && got[2].1.ends_with("a.png"));
    assert_eq!(got[0].2[0], 10);
    let mut once = DirectorySource::open(&d, false).unwrap();
    assert!(once.next_frame().unwrap().is_some());
    assert!(once.next_frame().unwrap().is_some());
    assert!(once.next_frame().unwrap().is_none());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn image_once_then_none() {
    let d = tmpdir("img");
    let p = d.join("x.png");
    write(&p, 5.0);
    let mut src = ImageSource::open(&p).unwrap();
    let f = src.next_frame().unwrap().unwrap();
    assert_eq!(f.seq, 0);
    assert!(f.timestamp_ms() > 0);
    assert!(src.next_frame().unwrap().is_none());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn missing_and_unreadable_files_are_named() {
    let d = tmpdir("bad");
    let missing = d.join("nope.png");
    let e = ImageSource::open(&missing).unwrap_err();
    assert!(matches!(e, CameraError::File { .. }));
    assert!(e.to_string().contains("nope.png"), "{e}");
    let junk = d.join("junk.png");
    std::fs::write(&junk, b"definitely not a png").unwrap();
    let e = ImageSource::open(&junk).unwrap_err().to_string();
    assert!(e.contains("junk.png") && e.contains("not a readable image"), "{e}");
    let e = ImageSource::open(&d).unwrap_err().to_string();
    assert!(e.contains("is a directory, not an image file"), "{e}");
    // An empty file is named as such (it was "OpenCV could not decode it").
    let empty_file = d.join("empty.png");
    std::fs::write(&empty_file, b"").unwrap();
    let e = ImageSource::open(&empty_file).unwrap_err().to_string();
    assert!(
        e.contains("empty.png") && e.contains("is empty (0 bytes), not an image file"),
        "{e}"
    );
    let e = VideoSource::open(&empty_file, false).err().unwrap().to_string();
    assert!(e.contains("is empty (0 bytes), not a video file"), "{e}");
    // A device is no image file (it was "no such image file").
    let e = ImageSource::open(std::path::Path::new("/dev/null"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/dev/null") && e.contains("is not a regular file"), "{e}");
    // A file without read permission says so (it was "OpenCV could not decode it"), where
    // the permission is enforced (not for root).
    use std::os::unix::fs::PermissionsExt;
    let locked = d.join("locked.png");
    std::fs::write(&locked, b"x").unwrap();
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o000)).unwrap();
    if std::fs::File::open(&locked).is_err() {
        let e = ImageSource::open(&locked).unwrap_err().to_string();
        assert!(
            e.contains("locked.png") && e.contains("cannot be read: Permission denied"),
            "{e}"
        );
    }
    // The file system's reason, for root too: a path through a file.
    let e = ImageSource::open(&junk.join("x.png")).unwrap_err().to_string();
    assert!(e.contains("cannot be read: Not a directory"), "{e}");
    // A video path the same way (it was "no such video file" for all of these).
    let e = VideoSource::open(std::path::Path::new("/dev/null"), false)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("is not a regular file") && e.contains("not a video file"),
        "{e}"
    );
    let e = VideoSource::open(&d, false).err().unwrap().to_string();
    assert!(e.contains("is a directory, not a video file"), "{e}");
    let e = DirectorySource::open(&d.join("no-dir"), false).unwrap_err().to_string();
    assert!(e.contains("no-dir"), "{e}");
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let e = DirectorySource::open(&empty, false).unwrap_err().to_string();
    assert!(e.contains("no image files"), "{e}");
    let e = VideoSource::open(&d.join("clip.avi"), false).err().unwrap().to_string();
    assert!(e.contains("clip.avi"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// A Motion JPEG clip of frames of uniform grey `levels` (OpenCV's own MJPEG writer, which
/// needs no FFmpeg), 64x48.
fn write_clip(path: &std::path::Path, levels: &[f64]) {
    use opencv::videoio::{self, VideoWriter, VideoWriterTrait, VideoWriterTraitConst};
    let code = VideoWriter::fourcc('M', 'J', 'P', 'G').unwrap();
    let size = opencv::core::Size::new(64, 48);
    let mut w = VideoWriter::new_with_backend(
        path.to_str().unwrap(),
        videoio::CAP_OPENCV_MJPEG,
        code,
        10.0,
        size,
        true,
    )
    .unwrap();
    assert!(w.is_opened().unwrap(), "OpenCV's MJPEG writer did not open {path:?}");
    for &level in levels {
        w.write(&Mat::new_rows_cols_with_default(48, 64, CV_8UC3, Scalar::all(level)).unwrap())
            .unwrap();
    }
    w.release().unwrap();
}

/// The grey level of a frame's first pixel, and its size.
fn level(f: &camera::Frame) -> (u8, i32, i32) {
    (
        f.image.at_2d::<opencv::core::Vec3b>(0, 0).unwrap()[1],
        f.width(),
        f.height(),
    )
}

#[test]
fn a_video_file_is_read_frame_by_frame_and_loops_when_asked() {
    let d = tmpdir("video");
    let clip = d.join("clip.avi");
    write_clip(&clip, &[10.0, 120.0, 230.0]);
    let near = |got: u8, want: u8| got.abs_diff(want) <= 3;
    // Once through: three frames in order, numbered 0, 1, 2, then the end.
    let mut once = VideoSource::open(&clip, false).unwrap();
    assert!(once.name().ends_with("clip.avi"));
    for (seq, want) in [(0, 10), (1, 120), (2, 230)] {
        let f = once.next_frame().unwrap().expect("a frame of the clip");
        let (got, w, h) = level(&f);
        assert_eq!((f.seq, w, h), (seq, 64, 48));
        assert!(near(got, want), "frame {seq}: level {got}, written {want}");
        assert!(f.source.ends_with("clip.avi"));
    }
    assert!(once.next_frame().unwrap().is_none(), "a clip that does not loop ends");
    // Looping: after the last frame the first again, the numbers going on.
    let mut looping = VideoSource::open(&clip, true).unwrap();
    let got: Vec<(u64, u8)> = (0..7)
        .map(|_| {
            let f = looping.next_frame().unwrap().expect("a looping clip never ends");
            (f.seq, level(&f).0)
        })
        .collect();
    assert_eq!(got.iter().map(|g| g.0).collect::<Vec<_>>(), (0..7).collect::<Vec<_>>());
    for (k, &(_, l)) in got.iter().enumerate() {
        assert!(near(l, [10, 120, 230][k % 3]), "frame {k}: level {l}");
    }
    // A file that is there but no video: an error naming it.
    let junk = d.join("junk.avi");
    std::fs::write(&junk, b"not a video at all").unwrap();
    let e = VideoSource::open(&junk, false).err().unwrap().to_string();
    assert!(e.contains("junk.avi"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn config_selects_the_source() {
    let d = tmpdir("cfg");
    let p = d.join("one.png");
    write(&p, 1.0);
    let cfg = shared::CameraSection {
        source: shared::CameraKind::Image,
        path: p.clone(),
        ..Default::default()
    };
    let mut src = camera::open(&cfg).unwrap();
    assert!(src.name().ends_with("one.png"));
    assert!(src.next_frame().unwrap().is_some());
    let cfg = shared::CameraSection {
        source: shared::CameraKind::Device,
        device: "/dev/no-such-video".into(),
        ..Default::default()
    };
    let e = camera::open(&cfg).err().unwrap().to_string();
    assert!(e.contains("/dev/no-such-video"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}
