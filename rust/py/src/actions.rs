//! Discrete action tables (CarRacing's).

use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use saac_core::actions::{ActionTable as CoreTable, CAR_RACING_HIGH, CAR_RACING_LOW, CAR_RACING_NAMES};

use saac_core::CoreError;

use crate::errors::CoreResult;

/// Discrete index -> continuous action table.
#[pyclass(module = "saac._core")]
struct ActionTable(CoreTable);

#[pymethods]
impl ActionTable {
    #[new]
    fn new(values: PyReadonlyArray2<'_, f32>, low: Vec<f32>, high: Vec<f32>) -> CoreResult<Self> {
        let dim = values.shape()[1];
        let v: Vec<f32> = values.as_array().iter().copied().collect();
        Ok(ActionTable(CoreTable::new(v, dim, &low, &high)?))
    }

    /// The default CarRacing table: rows [steer, gas, brake].
    #[staticmethod]
    fn car_racing() -> Self {
        ActionTable(CoreTable::car_racing())
    }

    #[staticmethod]
    fn car_racing_names() -> Vec<&'static str> {
        CAR_RACING_NAMES.to_vec()
    }

    #[staticmethod]
    fn car_racing_bounds() -> (Vec<f32>, Vec<f32>) {
        (CAR_RACING_LOW.to_vec(), CAR_RACING_HIGH.to_vec())
    }

    fn __len__(&self) -> usize {
        self.0.len()
    }

    fn __getitem__<'py>(&self, py: Python<'py>, index: isize) -> CoreResult<Bound<'py, PyArray1<f32>>> {
        if index < 0 {
            return Err(CoreError::invalid("action", index, format!("an integer in [0, {})", self.0.len())).into());
        }
        Ok(PyArray1::from_slice(py, self.0.get(index as usize)?))
    }

    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let rows = Array2::from_shape_vec((self.0.len(), self.0.dim()), self.0.values().to_vec()).expect("len * dim values");
        PyArray2::from_owned_array(py, rows)
    }
}


pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ActionTable>()
}
