//! A scene's request for a picture of its run: `output.preview`.
//!
//! `"preview": true` asks for the animated preview with the renderer's defaults,
//! `"preview": false` (or no key) for none, and an object sets it up:
//!
//! ```json
//! "output": {"frame_rate": 25, "preview": {"size": [480, 360], "camera": "azimuth=30:elevation=20", "frames": true}}
//! ```
//!
//! `size` is the preview's width and height in pixels (16 to 4096 each), `camera` a view
//! in the syntax of `thinwall render --camera` (the tool checks it before the run
//! starts), and `frames` asks for every frame as a PNG image too. The scene crate only
//! carries the request: `thinwall run` draws the preview when the run ends, with the
//! `render` crate, which sits above this one.

use serde::de::{self, Deserializer, MapAccess, Visitor};

/// The smallest and largest side of a preview, pixels.
pub const SIDE_RANGE: std::ops::RangeInclusive<u32> = 16..=4096;

/// What `output.preview` asks for, when it asks for a preview.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PreviewDesc {
    /// The preview's `[width, height]`, pixels; the renderer's default if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<ImageSize>,
    /// The camera, in the syntax of `thinwall render --camera`; framed from the scene's
    /// domain if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<String>,
    /// Whether every frame is also drawn as a PNG image.
    #[serde(default)]
    pub frames: bool,
}

/// An image's width and height, pixels, each in [`SIDE_RANGE`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "[u32; 2]", into = "[u32; 2]")]
pub struct ImageSize {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

impl TryFrom<[u32; 2]> for ImageSize {
    type Error = String;

    fn try_from([width, height]: [u32; 2]) -> Result<Self, String> {
        if !SIDE_RANGE.contains(&width) || !SIDE_RANGE.contains(&height) {
            return Err(format!(
                "{width} x {height} pixels: each side must be from {} to {}",
                SIDE_RANGE.start(),
                SIDE_RANGE.end()
            ));
        }
        Ok(Self { width, height })
    }
}

impl From<ImageSize> for [u32; 2] {
    fn from(s: ImageSize) -> Self {
        [s.width, s.height]
    }
}

/// Reads `output.preview`: `true`, `false` or a [`PreviewDesc`] object.
///
/// # Errors
/// The deserializer's, for anything else, or a fault inside the object (placed at its
/// own field).
pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Option<PreviewDesc>, D::Error> {
    struct Preview;

    impl<'de> Visitor<'de> for Preview {
        type Value = Option<PreviewDesc>;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("true, false or an object {\"size\", \"camera\", \"frames\"}")
        }

        fn visit_bool<E: de::Error>(self, on: bool) -> Result<Self::Value, E> {
            Ok(on.then(PreviewDesc::default))
        }

        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
            // The map's own access, so that a fault inside keeps its field and line.
            let desc = serde::Deserialize::deserialize(de::value::MapAccessDeserializer::new(map))?;
            Ok(Some(desc))
        }
    }

    deserializer.deserialize_any(Preview)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    struct Output {
        #[serde(default, deserialize_with = "deserialize")]
        preview: Option<PreviewDesc>,
    }

    fn parse(text: &str) -> Result<Option<PreviewDesc>, String> {
        serde_json::from_str::<Output>(text)
            .map(|o| o.preview)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn a_preview_is_a_flag_or_an_object() {
        assert_eq!(parse("{}").unwrap(), None);
        assert_eq!(parse(r#"{"preview": false}"#).unwrap(), None);
        assert_eq!(
            parse(r#"{"preview": true}"#).unwrap(),
            Some(PreviewDesc::default())
        );
        let desc = parse(r#"{"preview": {"size": [320, 200], "camera": "azimuth=10", "frames": true}}"#)
            .unwrap()
            .unwrap();
        assert_eq!(
            desc,
            PreviewDesc {
                size: Some(ImageSize {
                    width: 320,
                    height: 200
                }),
                camera: Some("azimuth=10".into()),
                frames: true,
            }
        );
    }

    #[test]
    fn a_bad_preview_is_refused_with_what_is_wrong() {
        let e = parse(r#"{"preview": "yes"}"#).unwrap_err();
        assert!(e.contains("true, false or an object"), "{e}");
        let e = parse(r#"{"preview": {"size": [8, 200]}}"#).unwrap_err();
        assert!(
            e.contains("8 x 200 pixels: each side must be from 16 to 4096"),
            "{e}"
        );
        let e = parse(r#"{"preview": {"colour": "red"}}"#).unwrap_err();
        assert!(e.contains("unknown field `colour`"), "{e}");
    }
}
