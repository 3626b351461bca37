//! Bevy glue: the [`GroomAsset`] and its `AssetLoader`s for `.hair`, glTF strands (`.gltf`, `.glb`) and
//! procedural recipes (`*.groom.ron`). Loading runs on Bevy's IO task pool; errors name the file.

use std::path::{Path, PathBuf};

use bevy::asset::io::Reader;
use bevy::asset::{
    Asset, AssetApp, AssetLoader, LoadContext, ParseAssetPathError, ReadAssetBytesError, RenderAssetUsages,
};
use bevy::mesh::{Indices, Mesh, PrimitiveTopology};
use bevy::prelude::{App, Handle, Plugin};
use bevy::reflect::TypePath;
use thiserror::Error;

use super::gltf::{GltfDocument, TriMesh, decode_uri};
use super::{GroomFileError, GroomFormat, Strands, parse};

/// A loaded groom: its strands, and the triangle meshes (head, scalp) of a glTF file as labeled
/// sub-assets `Mesh0`, `Mesh1`, ….
#[derive(Asset, TypePath, Debug)]
pub struct GroomAsset {
    /// The validated strands.
    pub strands: Strands,
    /// Triangle meshes from the same file (empty for `.hair` and recipes).
    #[dependency]
    pub meshes: Vec<Handle<Mesh>>,
}

/// What went wrong loading a groom asset.
#[derive(Debug, Error)]
pub enum GroomLoaderError {
    /// The file is unreadable or malformed (names the file, and the field or byte offset).
    #[error(transparent)]
    File(#[from] GroomFileError),
    /// An external glTF buffer could not be read.
    #[error("{path}: external buffer `{uri}`: {source}")]
    Buffer {
        /// The glTF file.
        path: PathBuf,
        /// The buffer's URI as written.
        uri: String,
        /// Why it could not be read.
        source: ReadAssetBytesError,
    },
    /// An external glTF buffer's URI is not a valid asset path.
    #[error("{path}: external buffer `{uri}`: {source}")]
    BadUri {
        /// The glTF file.
        path: PathBuf,
        /// The buffer's URI as written.
        uri: String,
        /// Why it does not parse.
        source: ParseAssetPathError,
    },
}

/// Registers [`GroomAsset`] and the three loaders.
pub struct StrandsPlugin;

impl Plugin for StrandsPlugin {
    fn build(&self, app: &mut App) {
        app.init_asset::<GroomAsset>()
            .register_asset_loader(HairLoader)
            .register_asset_loader(GltfStrandsLoader)
            .register_asset_loader(GroomRecipeLoader);
    }
}

/// Loads Cem Yuksel's `.hair` files.
#[derive(Default, TypePath)]
pub struct HairLoader;

/// Loads LINE_STRIP strands and triangle meshes from `.gltf` / `.glb`.
#[derive(Default, TypePath)]
pub struct GltfStrandsLoader;

/// Generates procedural grooms from `*.groom.ron` recipes.
#[derive(Default, TypePath)]
pub struct GroomRecipeLoader;

async fn read_all(reader: &mut dyn Reader, path: &Path) -> Result<Vec<u8>, GroomFileError> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .await
        .map_err(|source| GroomFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(bytes)
}

async fn load_parsed(
    format: GroomFormat,
    reader: &mut dyn Reader,
    cx: &LoadContext<'_>,
) -> Result<GroomAsset, GroomLoaderError> {
    let path = cx.path().path();
    let bytes = read_all(reader, path).await?;
    Ok(GroomAsset {
        strands: parse(format, path, &bytes)?,
        meshes: Vec::new(),
    })
}

impl AssetLoader for HairLoader {
    type Asset = GroomAsset;
    type Settings = ();
    type Error = GroomLoaderError;

    async fn load(&self, reader: &mut dyn Reader, _: &(), cx: &mut LoadContext<'_>) -> Result<GroomAsset, Self::Error> {
        load_parsed(GroomFormat::Hair, reader, cx).await
    }

    fn extensions(&self) -> &[&str] {
        &["hair"]
    }
}

impl AssetLoader for GroomRecipeLoader {
    type Asset = GroomAsset;
    type Settings = ();
    type Error = GroomLoaderError;

    async fn load(&self, reader: &mut dyn Reader, _: &(), cx: &mut LoadContext<'_>) -> Result<GroomAsset, Self::Error> {
        load_parsed(GroomFormat::GroomRon, reader, cx).await
    }

    fn extensions(&self) -> &[&str] {
        &["groom.ron"]
    }
}

impl AssetLoader for GltfStrandsLoader {
    type Asset = GroomAsset;
    type Settings = ();
    type Error = GroomLoaderError;

    async fn load(&self, reader: &mut dyn Reader, _: &(), cx: &mut LoadContext<'_>) -> Result<GroomAsset, Self::Error> {
        let path = cx.path().path().to_path_buf();
        let gltf_err = |source| GroomFileError::Gltf {
            path: path.clone(),
            source,
        };
        let doc = GltfDocument::parse(&read_all(reader, &path).await?).map_err(gltf_err)?;
        let mut buffers = Vec::new();
        for uri in doc.external_uris() {
            let (p, u) = (path.clone(), uri.clone());
            let asset_path =
                cx.path()
                    .resolve_embed_str(&decode_uri(&uri))
                    .map_err(|source| GroomLoaderError::BadUri {
                        path: p,
                        uri: u,
                        source,
                    })?;
            let bytes = cx.read_asset_bytes(asset_path).await;
            buffers.push(bytes.map_err(|source| GroomLoaderError::Buffer {
                path: path.clone(),
                uri,
                source,
            })?);
        }
        let scene = doc.read(buffers).map_err(gltf_err)?;
        let meshes = scene
            .meshes
            .iter()
            .enumerate()
            .map(|(i, m)| cx.add_labeled_asset(format!("Mesh{i}"), tri_mesh(m)))
            .collect();
        Ok(GroomAsset {
            strands: scene.strands,
            meshes,
        })
    }

    fn extensions(&self) -> &[&str] {
        &["gltf", "glb"]
    }
}

/// A glTF triangle mesh as a Bevy mesh: positions, normals (computed when the file has none), indices.
pub fn tri_mesh(m: &TriMesh) -> Mesh {
    let mut mesh = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default());
    mesh.insert_attribute(
        Mesh::ATTRIBUTE_POSITION,
        m.positions.iter().map(|p| p.to_array()).collect::<Vec<_>>(),
    );
    mesh.insert_attribute(
        Mesh::ATTRIBUTE_NORMAL,
        m.normals_or_smooth().iter().map(|n| n.to_array()).collect::<Vec<_>>(),
    );
    if let Some(i) = &m.indices {
        mesh.insert_indices(Indices::U32(i.clone()));
    }
    mesh
}

#[cfg(test)]
mod tests {
    use bevy::MinimalPlugins;
    use bevy::asset::{AssetPlugin, AssetServer, Assets, LoadState};
    use bevy::prelude::*;

    use super::*;

    fn app(assets: &str) -> App {
        let mut app = App::new();
        app.add_plugins((
            MinimalPlugins,
            AssetPlugin {
                file_path: assets.to_string(),
                ..default()
            },
        ))
        .init_asset::<Mesh>()
        .add_plugins(StrandsPlugin);
        app
    }

    fn wait(app: &mut App, h: &Handle<GroomAsset>) -> LoadState {
        for _ in 0..2000 {
            app.update();
            let state = app.world().resource::<AssetServer>().load_state(h);
            if state.is_loaded() || state.is_failed() {
                return state;
            }
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        panic!("asset did not load");
    }

    #[test]
    fn loads_the_shipped_procedural_groom_headless() {
        let mut app = app(&crate::package_dir().join("assets").to_string_lossy());
        let h: Handle<GroomAsset> = app.world().resource::<AssetServer>().load("grooms/default.groom.ron");
        assert!(wait(&mut app, &h).is_loaded());
        let grooms = app.world().resource::<Assets<GroomAsset>>();
        let g = grooms.get(&h).unwrap();
        g.strands.validate().unwrap();
        assert!(g.strands.strand_count() >= 10_000);
    }

    /// A glTF with an external buffer, a triangle and a line strip, and a `.hair` file, from a scratch asset folder.
    #[test]
    fn loads_gltf_with_meshes_and_hair_files() {
        let dir = std::env::temp_dir().join(format!("hair-lookdev-loader-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let floats = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        let bin: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
        std::fs::write(dir.join("sub/data 1.bin"), &bin).unwrap();
        let json = r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"data%201.bin","byteLength":36}],
            "bufferViews":[{"buffer":0,"byteLength":36}],
            "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0}},{"attributes":{"POSITION":0},"mode":3}]}]}"#;
        std::fs::write(dir.join("sub/g.gltf"), json).unwrap();
        let strands = Strands::from_polylines([&[glam::Vec3::ZERO, glam::Vec3::X][..]], 1e-4);
        std::fs::write(dir.join("g.hair"), crate::strands::hair_file::write(&strands).unwrap()).unwrap();
        std::fs::write(dir.join("bad.hair"), b"HAIR").unwrap();

        let mut app = app(dir.to_str().unwrap());
        let server = app.world().resource::<AssetServer>().clone();
        let (g, h, bad) = (
            server.load("sub/g.gltf"),
            server.load("g.hair"),
            server.load::<GroomAsset>("bad.hair"),
        );
        assert!(wait(&mut app, &g).is_loaded());
        assert!(wait(&mut app, &h).is_loaded());
        assert!(wait(&mut app, &bad).is_failed());
        let grooms = app.world().resource::<Assets<GroomAsset>>();
        let gltf = grooms.get(&g).unwrap();
        assert_eq!((gltf.strands.point_count(), gltf.meshes.len()), (3, 1));
        assert_eq!(grooms.get(&h).unwrap().strands, strands);
        let meshes = app.world().resource::<Assets<Mesh>>();
        assert_eq!(meshes.get(&gltf.meshes[0]).map(|m| m.count_vertices()), Some(3));
        std::fs::remove_dir_all(dir).ok();
    }
}
